"""EmptyDishwasher-v1 (RLBench / The Colosseum ``empty_dishwasher``): open the dishwasher's door, pull its rack out,
take the plate out and put it on the table.

A dishwasher (a 30 x 34 x 30 cm open-fronted body on a 5 cm plinth, built from boxes, its top open over the front
10 cm) stands in front of the robot, its front towards it. Its door (29 cm tall, hinged along its bottom edge, with a
4 cm lip standing above the body's top to pull it by) is shut; it opens towards the robot down to horizontal (90
degrees), its inner face then level with the body's floor, and stays where it is left (joint friction) until gravity
outweighs that, past 7 to 18 degrees (with its size). A rack (a tray with 3 cm walls and a 6 cm handle tab on its
front wall) slides out on a prismatic joint over the open door (up to 24 cm). A plate (13 cm across, 1.2 cm thick)
stands on edge in the rack's slot.
Randomizations: the dishwasher's position (its front face's centre at x in [0.10, 0.14], y in [-0.05, 0.05]) and
yaw (+-0.15 rad about facing the robot).
Success (RLBench: the plate is no longer detected inside the dishwasher): the plate's centre is outside the
dishwasher's body, open door and rack (their footprint up to the body's top), it rests low on the table (centre
under 10 cm) and it is not grasped.
Deviations from RLBench: RLBench's dishwasher is a mesh model whose base may turn +-90 degrees; here the yaw range is
+-0.15 rad, the door has a lip to hook (RLBench's door is pulled by its top edge), and the body's top is open over
its front 10 cm, where the arm reaches down to the rack's handle (under a full top the Panda's wrist hits it).
RLBench's success is only "not in the dishwasher"; here the plate must also be released low on the table, as the
task's description asks.
"""
from __future__ import annotations

import numpy as np
import sapien
import torch

from mani_skill.utils.registration import register_env

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import (ColosseumEnv, add_box, add_cylinder, add_link, build_dynamic, in_box, material, place,
                                  rotate_z)

# Dishwasher frame: origin on the table under the middle of the front face's bottom edge, +x out of the front
# (towards the robot), z up. The body fills x in [-DEPTH, 0].
DEPTH, HALF_WIDTH, TOP, FLOOR_TOP, WALL = 0.30, 0.17, 0.30, 0.05, 0.01
TOP_OPEN = 0.10
DOOR_HEIGHT, DOOR_THICK, DOOR_GAP = 0.29, 0.015, 0.002  # the door stands DOOR_HEIGHT - (TOP - FLOOR_TOP) over the top
DOOR_OPEN = np.pi / 2
DOOR_FRICTION, DOOR_DAMPING, DOOR_DENSITY = 0.08, 0.2, 300.0
RACK_FRONT, RACK_DEPTH, RACK_HALF_WIDTH, RACK_LIFT = -0.045, 0.24, 0.155, 0.003  # its front wall's outer face (x)
RACK_BOTTOM, RACK_WALL, RACK_WALL_HEIGHT = 0.005, 0.003, 0.03
RACK_TRAVEL, RACK_DAMPING = 0.24, 3.0
TAB_HALF = (0.0175, 0.004, 0.03)  # the handle tab on the rack's front wall (x out of the wall, y, z)
SLOT_INNER, SLOT_HALF = 0.012, (0.06, 0.003, 0.01)  # the slot's rails either side of the plate (y from the centre)
PLATE_RADIUS, PLATE_HALF_THICK = 0.065, 0.006
PLATE_X = RACK_FRONT - 0.09  # the plate's centre in the shut rack (dishwasher frame)
FRONT_X, FRONT_Y, YAW = (0.10, 0.14), (-0.05, 0.05), (-0.15, 0.15)
FACING = np.pi  # the dishwasher frame's +x along world -x
ON_TABLE_BELOW = 0.10
TO_Y = sapien.Pose(q=[0.7071068, 0.0, 0.0, 0.7071068])  # a revolute joint turns about its frame's x: turn it to y


def _body(link, s: float) -> None:
    steel, inner, dark = material((0.75, 0.76, 0.78), 0.3, 0.7), material((0.55, 0.57, 0.6), 0.4, 0.5), material((0.15, 0.15, 0.16), 0.5)
    add_box(link, (-DEPTH / 2, 0, FLOOR_TOP / 2), (DEPTH / 2, HALF_WIDTH, FLOOR_TOP / 2), dark, s)  # plinth and floor
    add_box(link, (-DEPTH + WALL / 2, 0, (FLOOR_TOP + TOP) / 2), (WALL / 2, HALF_WIDTH, (TOP - FLOOR_TOP) / 2), inner, s)
    for sy in (-1, 1):
        add_box(link, (-DEPTH / 2, sy * (HALF_WIDTH - WALL / 2), (FLOOR_TOP + TOP) / 2),
                (DEPTH / 2, WALL / 2, (TOP - FLOOR_TOP) / 2), steel, s)
    # The top, open over its front TOP_OPEN (the arm reaches down through there to the rack's handle).
    add_box(link, (-(DEPTH + TOP_OPEN) / 2, 0, TOP - WALL / 2), ((DEPTH - TOP_OPEN) / 2, HALF_WIDTH, WALL / 2), steel, s)


def _door(link, s: float) -> None:
    """In the hinge's frame (on the floor's front edge): the shut door stands up from it, in front of the body."""
    steel, dark = material((0.8, 0.81, 0.83), 0.25, 0.8), material((0.12, 0.12, 0.13), 0.4)
    add_box(link, (DOOR_GAP + DOOR_THICK / 2, 0, DOOR_HEIGHT / 2), (DOOR_THICK / 2, HALF_WIDTH, DOOR_HEIGHT / 2), steel, s)
    add_box(link, (DOOR_GAP + DOOR_THICK + 0.001, 0, DOOR_HEIGHT - 0.06), (0.001, HALF_WIDTH - 0.03, 0.02), dark, s,
            collision=False)  # the control panel


def _rack(link, s: float) -> None:
    """In the rack's frame (its front wall's outer face, on its bottom's underside)."""
    wire = material((0.35, 0.37, 0.42), 0.4, 0.6)
    add_box(link, (-RACK_DEPTH / 2, 0, RACK_BOTTOM / 2), (RACK_DEPTH / 2, RACK_HALF_WIDTH, RACK_BOTTOM / 2), wire, s)
    z = RACK_BOTTOM + RACK_WALL_HEIGHT / 2
    for x in (-RACK_WALL, -RACK_DEPTH + RACK_WALL):
        add_box(link, (x, 0, z), (RACK_WALL, RACK_HALF_WIDTH, RACK_WALL_HEIGHT / 2), wire, s)
    for sy in (-1, 1):
        add_box(link, (-RACK_DEPTH / 2, sy * (RACK_HALF_WIDTH - RACK_WALL), z), (RACK_DEPTH / 2, RACK_WALL, RACK_WALL_HEIGHT / 2),
                wire, s)
        add_box(link, (PLATE_X - RACK_FRONT, sy * (SLOT_INNER + SLOT_HALF[1]), RACK_BOTTOM + SLOT_HALF[2]), SLOT_HALF,
                wire, s)
    add_box(link, (TAB_HALF[0], 0, RACK_BOTTOM + TAB_HALF[2]), TAB_HALF, wire, s)  # the handle tab, out of the wall


def build_dishwasher(scene, s: float):
    """The dishwasher articulation (scaled by ``s`` about its origin): joint 0 the door (0 shut, DOOR_OPEN lying
    open), joint 1 the rack (metres pulled out)."""
    builder = scene.create_articulation_builder()
    body = add_link(builder, "dishwasher_body", lambda link: _body(link, s))
    door = add_link(builder, "dishwasher_door", lambda link: _door(link, s), parent=body)
    for shape in door.collision_records:
        shape.density = DOOR_DENSITY
    door.set_joint_name("dishwasher_door_joint")
    # A positive angle about +y tips the door's top towards +x (the robot).
    door.set_joint_properties(type="revolute", limits=[[0.0, DOOR_OPEN]],
                              pose_in_parent=sapien.Pose([0.0, 0.0, FLOOR_TOP * s], TO_Y.q), pose_in_child=TO_Y,
                              friction=0.0, damping=DOOR_DAMPING)
    rack = add_link(builder, "dishwasher_rack", lambda link: _rack(link, s), parent=body)
    rack.set_joint_name("dishwasher_rack_joint")
    frame = sapien.Pose([RACK_FRONT * s, 0.0, (FLOOR_TOP + RACK_LIFT) * s])
    rack.set_joint_properties(type="prismatic", limits=[[0.0, RACK_TRAVEL * s]], pose_in_parent=frame,
                              pose_in_child=sapien.Pose(), friction=0.0, damping=RACK_DAMPING)
    builder.initial_pose = sapien.Pose([0.4, 0.0, 0.0])
    dishwasher = builder.build(name="dishwasher", fix_root_link=True)
    dishwasher.joints_map["dishwasher_door_joint"].set_friction(DOOR_FRICTION)
    return dishwasher


def _plate(builder, s: float) -> None:
    add_cylinder(builder, (0, 0, 0), PLATE_RADIUS, PLATE_HALF_THICK, material((0.95, 0.95, 0.92), 0.2), s,
                 axis=TO_Y, density=800.0)  # on edge, its faces towards +-y


@register_env("EmptyDishwasher-v1", max_episode_steps=800)
class EmptyDishwasherEnv(ColosseumEnv):
    INSTRUCTION = "empty the dishwasher"

    def _load_task_objects(self, options: dict) -> None:
        self.dishwasher = build_dishwasher(self.scene, self.object_scale("dishwasher"))
        s = self.object_scale("plate")
        self.plate = build_dynamic(self.scene, "plate", lambda b: _plate(b, s), (0.6, 0.0, PLATE_RADIUS * s))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        xyz = self.uniform_position(env_idx, FRONT_X, FRONT_Y)
        yaw = FACING + self.uniform(env_idx, *YAW)
        place(self.dishwasher, xyz, yaw_quaternion(yaw))
        self.dishwasher.set_qpos(torch.zeros(b, 2, device=self.device))
        d, p = self.object_scale("dishwasher"), self.object_scale("plate")
        local = torch.tensor([PLATE_X * d, 0.0], device=self.device).expand(b, 2)
        plate = torch.zeros(b, 3, device=self.device)
        plate[:, :2] = xyz[:, :2] + rotate_z(local, yaw)
        plate[:, 2] = (FLOOR_TOP + RACK_LIFT + RACK_BOTTOM) * d + PLATE_RADIUS * p + 0.001
        place(self.plate, plate, yaw_quaternion(yaw))

    def door_angle(self) -> torch.Tensor:
        """(num_envs,) the door's hinge angle (0 shut, pi/2 lying open)."""
        return self.dishwasher.get_qpos()[:, 0]

    def rack_out(self) -> torch.Tensor:
        """(num_envs,) how far the rack is pulled out (m)."""
        return self.dishwasher.get_qpos()[:, 1]

    def frame(self) -> tuple[torch.Tensor, torch.Tensor]:
        """((num_envs, 3) world origin, (num_envs,) yaw) of the dishwasher frame (one pose read: they are slow)."""
        pose = self.dishwasher.pose
        return pose.p, 2 * torch.atan2(pose.q[:, 3], pose.q[:, 0])

    def to_world(self, local: torch.Tensor, frame: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
        """(num_envs, 3) world points of (num_envs, 3) dishwasher-frame points (already scaled)."""
        p, yaw = self.frame() if frame is None else frame
        return torch.cat([p[:, :2] + rotate_z(local[:, :2], yaw), p[:, 2:] + local[:, 2:]], dim=1)

    def evaluate(self) -> dict[str, torch.Tensor]:
        s = self.object_scale("dishwasher")
        frame = self.frame()
        # The dishwasher's footprint: the body, and in front of it as far as the open door and the rack reach.
        x0, x1 = -DEPTH * s, DOOR_HEIGHT * s
        centre = torch.tensor([(x0 + x1) / 2, 0.0, TOP * s / 2], device=self.device).expand(self.num_envs, 3)
        inside = in_box(self.plate.pose.p, self.to_world(centre, frame), ((x1 - x0) / 2, HALF_WIDTH * s, TOP * s / 2),
                        frame[1])
        low = self.plate.pose.p[:, 2] < ON_TABLE_BELOW
        success = ~inside & low & ~self.agent.is_grasping(self.plate)
        return dict(success=success, plate_in_dishwasher=inside, door_angle=self.door_angle(),
                    rack_out=self.rack_out(), variation=self._variation.clone())

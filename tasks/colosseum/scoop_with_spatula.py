"""ScoopWithSpatula-v1 (RLBench / The Colosseum ``scoop_with_spatula``): scoop up the cube with the spatula and lift
it.

A spatula lies on the table pointing away from the robot: a wooden handle (14 x 1.8 x 1.8 cm) on two small feet,
a neck, and a thin steel blade (8 x 7 cm, 3 mm thick, 3 mm above the table); a 3 cm cube stands ahead of the blade.
The blade stands for an edge thinner than the simulation's contacts resolve: it collides with the cube only (not
with the table, the robot or distractors), so a blade slid just below the table's surface passes under the cube, and
lifting it lifts the cube.
Randomizations: the cube's position (x in [0.0, 0.08], y in [-0.08, 0.08]); the spatula's yaw (+-0.3 rad, the
cube ahead of its axis, up to 1 cm aside) and its blade's gap to the cube (2 to 4 cm).
Success (RLBench: the cube is detected by the sensor above the table and the spatula is grasped): the cube's bottom
is at least 5 cm above the table, its centre over the blade, and the spatula is grasped.
Deviation from RLBench: RLBench's blade slides between the cube and the table; here the blade passes through the
table (see above), so the scoop does not depend on the friction between blade, cube and table.
"""
from __future__ import annotations

import sapien
import sapien.physx as physx
import torch

from mani_skill.utils.registration import register_env

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import ColosseumEnv, add_box, build_dynamic, material, place, rotate_z

# The spatula's frame: origin on the table under the grasp point (the handle's front foot), x along it to the blade.
HANDLE = ((-0.03, 0.0, 0.019), (0.07, 0.009, 0.009))  # centre, half extents
FEET = ((-0.05, 0.0, 0.005), (0.0, 0.0, 0.005))
FOOT_HALF = (0.006, 0.008, 0.005)
BLADE = ((0.11, 0.0, 0.0045), (0.04, 0.035, 0.0015))
HANDLE_DENSITY, BLADE_DENSITY = 600.0, 300.0  # the centre of mass over the feet (x = -0.005)
BLADE_GROUP = 2  # collision bit shared by the blade and the cube only (the table and the robot lack it)
CUBE_HALF = 0.015
CUBE_X, CUBE_Y = (0.0, 0.08), (-0.08, 0.08)
SPATULA_YAW, ASIDE, GAP = (-0.3, 0.3), (-0.01, 0.01), (0.02, 0.04)
LIFTED = 0.05
STEEL = physx.PhysxMaterial(0.3, 0.3, 0.0)


def _spatula_parts(builder, scale: float) -> None:
    """The blade first (its collision shape is the actor's first, see ``blade_shape``), then the handle."""
    steel, wood = material((0.75, 0.76, 0.78), 0.3, 0.9), material((0.2, 0.12, 0.07), 0.7)
    centre, half = BLADE
    builder.add_box_collision(sapien.Pose([c * scale for c in centre]), half_size=[h * scale for h in half],
                              material=STEEL, density=BLADE_DENSITY)
    builder.add_box_visual(sapien.Pose([c * scale for c in centre]), half_size=[h * scale for h in half],
                           material=steel)
    # The neck from the handle's front end down to the blade (visual only).
    add_box(builder, (0.055, 0.0, 0.012), (0.017, 0.006, 0.002), steel, scale, collision=False,
            q=(0.9848, 0.0, 0.1736, 0.0))
    centre, half = HANDLE
    builder.add_box_collision(sapien.Pose([c * scale for c in centre]), half_size=[h * scale for h in half],
                              density=HANDLE_DENSITY)
    builder.add_box_visual(sapien.Pose([c * scale for c in centre]), half_size=[h * scale for h in half],
                           material=wood)
    for foot in FEET:
        builder.add_box_collision(sapien.Pose([c * scale for c in foot]), half_size=[h * scale for h in FOOT_HALF],
                                  density=HANDLE_DENSITY)
        builder.add_box_visual(sapien.Pose([c * scale for c in foot]), half_size=[h * scale for h in FOOT_HALF],
                               material=wood)


def _join_blade_group(shapes) -> None:
    for shape in shapes:
        g = shape.get_collision_groups()
        shape.set_collision_groups([g[0] | BLADE_GROUP, g[1] | BLADE_GROUP, g[2], g[3]])


@register_env("ScoopWithSpatula-v1", max_episode_steps=400)
class ScoopWithSpatulaEnv(ColosseumEnv):
    INSTRUCTION = "scoop up the cube and lift it with the spatula"

    def _load_task_objects(self, options: dict) -> None:
        s = self.object_scale("spatula")
        self.spatula = build_dynamic(self.scene, "spatula", lambda b: _spatula_parts(b, s), (-0.2, 0.0, 0.0))
        for body in self.spatula._bodies:
            body.collision_shapes[0].set_collision_groups([BLADE_GROUP, BLADE_GROUP, 0, 0])  # the blade
        c = self.object_scale("cube")
        self.cube = build_dynamic(self.scene, "cube", lambda b: add_box(b, (0, 0, 0), (CUBE_HALF,) * 3,
                                                                         material((0.9, 0.15, 0.1), 0.6), c),
                                  (0.04, 0.0, CUBE_HALF * c))
        for body in self.cube._bodies:
            _join_blade_group(body.collision_shapes)

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        s, c = self.object_scale("spatula"), self.object_scale("cube")
        cube = self.uniform_position(env_idx, CUBE_X, CUBE_Y, CUBE_HALF * c)
        place(self.cube, cube)
        yaw = self.uniform(env_idx, *SPATULA_YAW)
        # The spatula's origin: behind the cube along its axis, the blade's front GAP short of the cube's back face.
        behind = (BLADE[0][0] + BLADE[1][0]) * s + CUBE_HALF * c + self.uniform(env_idx, *GAP)
        local = torch.stack([-behind, self.uniform(env_idx, *ASIDE)], dim=1)
        spatula = torch.zeros(b, 3, device=self.device)
        spatula[:, :2] = cube[:, :2] + rotate_z(local, yaw)
        place(self.spatula, spatula, yaw_quaternion(yaw))

    def spatula_yaw(self) -> torch.Tensor:
        q = self.spatula.pose.q
        return 2 * torch.atan2(q[:, 3], q[:, 0])

    def blade_center(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the blade's top face."""
        s = self.object_scale("spatula")
        top = torch.tensor([[BLADE[0][0] * s, 0.0, (BLADE[0][2] + BLADE[1][2]) * s, 1.0]], device=self.device)
        return (self.spatula.pose.to_transformation_matrix() @ top[..., None])[:, :3, 0]

    def evaluate(self) -> dict[str, torch.Tensor]:
        s, c = self.object_scale("spatula"), self.object_scale("cube")
        blade = self.blade_center()
        frame = self.spatula.pose.to_transformation_matrix()[:, :3, :3]
        d = torch.einsum("bji,bj->bi", frame, self.cube.pose.p - blade)  # in the spatula's frame
        over = (d[:, 0].abs() <= BLADE[1][0] * s) & (d[:, 1].abs() <= BLADE[1][1] * s)
        lifted = self.cube.pose.p[:, 2] - CUBE_HALF * c >= LIFTED
        grasped = self.agent.is_grasping(self.spatula)
        return dict(success=over & lifted & grasped, cube_lifted=lifted, variation=self._variation.clone())

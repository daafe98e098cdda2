"""StraightenRope-v1 (RLBench / The Colosseum ``straighten_rope``): lay the rope straight, each end on its target.

The rope is a chain of 10 capsules (2.2 cm thick, joints 3.5 cm apart: 37 cm long end to end), an articulation
with a free root (the head segment) and two revolute joints between neighbouring segments, a yaw joint (turning in
the table plane, +-1.3 rad) and a pitch joint (bending up and down, +-0.8 rad) on a small link between them; the
joints are damped so the rope comes to rest, and the segments do not collide with each other. Two flat 6 cm squares
on the table mark where a straight rope's end segments lie: the head's target and, 31.5 cm away, the tail's.
Randomizations: the targets' midpoint (x in [-0.04, 0.04], y in [-0.03, 0.03]) and the line's yaw about the y
axis (+-0.3 rad); the rope lies in a wave between them: its head 4-8 cm in from the head's target and up to 4 cm
to the side, heading towards the tail's target (+-0.3 rad), bent along a sine of amplitude 0.7-1.1 rad
(0.6-0.9 rad per segment, random phase), shrunk in steps of a fifth where a segment would lie beyond |x| = 0.15
(out of the arm's easy reach).
Success (RLBench: the head and the tail are detected by the sensors at their targets): the head segment's centre
is over the head's target and the tail segment's over the tail's (within 3 cm of their centres along both sides),
both less than 3 cm above the table.
Deviations from RLBench: RLBench's rope (CoppeliaSim's rope model, small rigid segments on joints) is replaced by
this capsule chain, and its success sensors are not drawn; here the targets are drawn on the table, since the
rope's randomized start does not give their places away.
"""
from __future__ import annotations

import numpy as np
import sapien
import sapien.physx as physx
import torch

from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.pose import Pose

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import ColosseumEnv, add_box, build_fixture, material, place, rotate_z

SEGMENTS = 10
PITCH = 0.035  # joint to joint along a segment
RADIUS = 0.011
ROPE_DENSITY = 800.0  # kg/m^3: 11 g a segment
JOINT_DAMPING = 2e-3  # N m s / rad
YAW_LIMIT, PITCH_LIMIT = 1.3, 0.8
SPAN = (SEGMENTS - 1) * PITCH  # between the end segments' centres when the rope is straight
TARGET_HALF = 0.03
ON_TABLE_BELOW = 0.03
MID_X, MID_Y, LINE_YAW = (-0.04, 0.04), (-0.03, 0.03), (-0.3, 0.3)
HEAD_IN, HEAD_SIDE, HEADING = (0.04, 0.08), (-0.04, 0.04), (-0.3, 0.3)
WAVE_AMPLITUDE, WAVE_FREQUENCY = (0.7, 1.1), (0.6, 0.9)
REACH_X = 0.15  # the rope's segments start within |x| <= this: the arm reaches them top-down
NO_SELF_COLLISION_BIT = 28  # collision group 2: shapes sharing a bit there do not collide
ROPE_GRIP = physx.PhysxMaterial(0.9, 0.9, 0.0)
TO_Z = [0.7071068, 0.0, -0.7071068, 0.0]  # turns a joint's axis (its frame's x) to the segment's z: yaw
TO_Y = [0.7071068, 0.0, 0.0, 0.7071068]  # ... to the segment's y: pitch


def _build_rope(scene, name: str):
    """The chain: segment links rope_0 (the head, the free root) .. rope_{n-1} (the tail), each along its own x,
    with a joint link between each pair: parent segment -(yaw)- joint link -(pitch)- child segment."""
    builder = scene.create_articulation_builder()
    cord, ends = material((0.85, 0.75, 0.55), 0.9), material((0.45, 0.25, 0.15), 0.9)
    parent = None
    for k in range(SEGMENTS):
        if parent is not None:
            hinge = builder.create_link_builder(parent)
            hinge.set_name(f"{name}_joint_{k}")
            hinge.set_joint_name(f"{name}_yaw_{k}")
            hinge.set_joint_properties("revolute", [[-YAW_LIMIT, YAW_LIMIT]], sapien.Pose([PITCH / 2, 0, 0], TO_Z),
                                       sapien.Pose(q=TO_Z), damping=JOINT_DAMPING)
            hinge.set_mass_and_inertia(2e-3, sapien.Pose(), np.full(3, 2e-8))
            parent = hinge
        link = builder.create_link_builder(parent)
        link.set_name(f"{name}_{k}")
        link.collision_groups = [1, 1, 1 << NO_SELF_COLLISION_BIT, 0]
        link.add_capsule_collision(radius=RADIUS, half_length=PITCH / 2, material=ROPE_GRIP, density=ROPE_DENSITY)
        link.add_capsule_visual(radius=RADIUS, half_length=PITCH / 2, material=ends if k in (0, SEGMENTS - 1) else cord)
        if parent is not None:
            link.set_joint_name(f"{name}_pitch_{k}")
            link.set_joint_properties("revolute", [[-PITCH_LIMIT, PITCH_LIMIT]], sapien.Pose(q=TO_Y),
                                      sapien.Pose([-PITCH / 2, 0, 0], TO_Y), damping=JOINT_DAMPING)
        parent = link
    builder.initial_pose = sapien.Pose([0.0, -SPAN / 2, RADIUS], [0.7071068, 0.0, 0.0, 0.7071068])
    return builder.build(name=name, fix_root_link=False)


def _target_parts(builder) -> None:
    add_box(builder, (0, 0, 0.0005), (TARGET_HALF, TARGET_HALF, 0.0005), material((0.9, 0.9, 0.9), 0.8),
            collision=False)


@register_env("StraightenRope-v1", max_episode_steps=400)
class StraightenRopeEnv(ColosseumEnv):
    INSTRUCTION = "straighten rope"

    def _load_task_objects(self, options: dict) -> None:
        self.rope = _build_rope(self.scene, "rope")
        self.head_target = build_fixture(self.scene, "head_target", _target_parts, (0.0, -SPAN / 2, 0.0))
        self.tail_target = build_fixture(self.scene, "tail_target", _target_parts, (0.0, SPAN / 2, 0.0))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        mid = self.uniform_position(env_idx, MID_X, MID_Y)
        line = self.uniform(env_idx, *LINE_YAW) + np.pi / 2  # the head-to-tail direction (about +y)
        along = torch.stack([torch.cos(line), torch.sin(line)], dim=1)
        q = yaw_quaternion(line)
        for target, sign in ((self.head_target, -1.0), (self.tail_target, 1.0)):
            xyz = mid.clone()
            xyz[:, :2] += sign * SPAN / 2 * along
            place(target, xyz, q)
        # The rope: its head in from the head's target, then a wave towards the tail's.
        offset = torch.stack([self.uniform(env_idx, *HEAD_IN), self.uniform(env_idx, *HEAD_SIDE)], dim=1)
        head = mid.clone()
        head[:, :2] += -SPAN / 2 * along + rotate_z(offset, line)
        head[:, 2] = RADIUS
        amplitude, frequency = self.uniform(env_idx, *WAVE_AMPLITUDE), self.uniform(env_idx, *WAVE_FREQUENCY)
        phase = self.uniform(env_idx, 0.0, 2 * np.pi)
        k = torch.arange(SEGMENTS, device=self.device, dtype=torch.float32)
        wave = amplitude[:, None] * torch.sin(frequency[:, None] * k + phase[:, None])
        wave, start = wave - wave[:, :1], self.uniform(env_idx, *HEADING)[:, None]  # relative to the line
        # The wave shrinks in steps of a fifth until every segment lies within the arm's reach (|x| <= REACH_X).
        heading = wave + start
        for shrink in (0.8, 0.6, 0.4, 0.2, 0.0):
            beyond = self._segment_x(head, line, heading).abs().max(dim=1).values > REACH_X
            heading = torch.where(beyond[:, None], shrink * wave + start, heading)
        turns = (heading[:, 1:] - heading[:, :-1]).clamp(-YAW_LIMIT, YAW_LIMIT)
        qpos = torch.zeros(b, 2 * (SEGMENTS - 1), device=self.device)
        qpos[:, 0::2] = turns
        place(self.rope, head, yaw_quaternion(line + heading[:, 0]))
        self.rope.set_qpos(qpos)

    @staticmethod
    def _segment_x(head: torch.Tensor, line: torch.Tensor, heading: torch.Tensor) -> torch.Tensor:
        """(b, SEGMENTS) x of the segment centres of a flat rope whose head is at ``head`` and whose segments head
        along ``line + heading``."""
        step = PITCH * torch.cos(line[:, None] + heading)  # along x, over each segment's length
        between = torch.cumsum(0.5 * (step[:, :-1] + step[:, 1:]), dim=1)  # from the head's centre
        return head[:, :1] + torch.cat([torch.zeros_like(between[:, :1]), between], dim=1)

    def end_segments(self) -> tuple[Pose, Pose]:
        """The head's and the tail's segment link poses."""
        return self.rope.links_map["rope_0"].pose, self.rope.links_map[f"rope_{SEGMENTS - 1}"].pose

    def evaluate(self) -> dict[str, torch.Tensor]:
        head, tail = self.end_segments()
        on = []
        for end, target in ((head, self.head_target), (tail, self.tail_target)):
            d = end.p - target.pose.p
            yaw = 2 * torch.atan2(target.pose.q[:, 3], target.pose.q[:, 0])
            inside = (rotate_z(d[:, :2], -yaw).abs() <= TARGET_HALF).all(dim=1)
            on.append(inside & (end.p[:, 2] < ON_TABLE_BELOW))
        return dict(success=on[0] & on[1], head_on_target=on[0], tail_on_target=on[1],
                    variation=self._variation.clone())

"""StackCups-v1 (RLBench / The Colosseum ``stack_cups``): stack the other two cups in the cup of the named colour.

Three identical tapered cups (5.6 cm wide at the bottom, 8.4 cm at the rim, 8 cm tall; walls of sixteen tilted boards
on a round bottom) stand in a row along y; the taper lets one nest 3.8 cm above the bottom of another.
Randomizations: the row's position (x in [-0.02, 0.05], y in [-0.02, 0.02]) and which colour stands where.
Variations: the colour of the cup to stack in (red, green, blue).
Success (RLBench: both other cups are detected in the named one): each other cup's axis is within 1.5 cm of
the named cup's, both sit low enough to be nested (bottoms less than 9.6 cm above the named cup's), upright,
and neither is grasped.
"""
from __future__ import annotations

import numpy as np
import sapien
import torch

from mani_skill.utils.registration import register_env

from tasks.colosseum.base import COLORS, ColosseumEnv, add_box, add_cylinder, build_dynamic, material, place

R0, R1, HEIGHT, WALL, BOTTOM = 0.028, 0.042, 0.08, 0.003, 0.006  # outer radii bottom / rim, height, half thickness
SEGMENTS = 16
NEST_STEP = 0.038  # a nested cup's bottom above the bottom of the cup it sits in (the boards' corners bear)
SPACING = 0.14
ROW_X, ROW_Y = (-0.02, 0.05), (-0.02, 0.02)
NESTED_XY, NESTED_BELOW, UPRIGHT_TILT = 0.015, 2 * NEST_STEP + 0.02, 0.3


def _cup_parts(builder, rgb, scale: float) -> None:
    """The cup's frame: origin at the centre of its bottom face, z up its axis."""
    mat = material(rgb, 0.5)
    tilt = np.arctan2(R1 - R0, HEIGHT)
    half_height = HEIGHT / 2 / np.cos(tilt)
    half_width = R0 * np.tan(np.pi / SEGMENTS)  # boards as wide as the bottom's facets: narrow slits open up the rim
    for k in range(SEGMENTS):
        a = 2 * np.pi * k / SEGMENTS
        yaw = sapien.Pose(q=[np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)])
        lean = sapien.Pose(q=[np.cos(tilt / 2), 0.0, np.sin(tilt / 2), 0.0])  # top outwards
        radius = (R0 + R1) / 2 - WALL
        pose = sapien.Pose([radius * np.cos(a), radius * np.sin(a), HEIGHT / 2]) * yaw * lean
        add_box(builder, pose.p, (WALL, half_width, half_height), mat, scale, q=pose.q)
    add_cylinder(builder, (0, 0, BOTTOM / 2), R0 - WALL, BOTTOM / 2, mat, scale)


@register_env("StackCups-v1", max_episode_steps=500)
class StackCupsEnv(ColosseumEnv):
    VARIATION_NAMES = ("red", "green", "blue")
    INSTRUCTION = "stack the other cups on top of the {} cup"

    def _load_task_objects(self, options: dict) -> None:
        self.cups = []
        for k, name in enumerate(self.VARIATION_NAMES):
            s = self.object_scale(f"cup_{k}")
            self.cups.append(build_dynamic(self.scene, f"cup_{k}", lambda b, s=s, name=name: _cup_parts(b, COLORS[name], s),
                                           (0.0, (k - 1) * SPACING, 0.0)))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        row = self.uniform_position(env_idx, ROW_X, ROW_Y)
        slots = self.permutation(env_idx, len(self.cups))  # colour k stands in slot [k]
        for k, cup in enumerate(self.cups):
            xyz = row.clone()
            xyz[:, 1] += (slots[:, k] - 1).float() * SPACING
            place(cup, xyz)

    def target_cup(self):
        return self.cups[int(self._variation[0])]

    def evaluate(self) -> dict[str, torch.Tensor]:
        n = self.num_envs
        p = torch.stack([c.pose.p for c in self.cups], dim=1)  # (B, 3, 3)
        up = torch.stack([c.pose.to_transformation_matrix()[:, 2, 2] for c in self.cups], dim=1)
        grasped = torch.stack([self.agent.is_grasping(c) for c in self.cups], dim=1)
        target = p[torch.arange(n), self._variation]
        near = torch.linalg.norm(p[..., :2] - target[:, None, :2], dim=2) < NESTED_XY
        low = (p[..., 2] - target[:, None, 2]) < NESTED_BELOW
        ok = near & low & (torch.acos(up.clamp(-1.0, 1.0)) < UPRIGHT_TILT) & ~grasped
        return dict(success=ok.all(dim=1), nested=ok.sum(dim=1) - 1, variation=self._variation.clone())

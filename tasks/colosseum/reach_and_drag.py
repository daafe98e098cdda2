"""ReachAndDrag-v1 (RLBench / The Colosseum ``reach_and_drag``): use the stick to drag the cube onto the target of
the named colour.

A 26 cm stick lies along y at the robot's left; a 4 cm cube stands beyond the three 10 cm square targets (red,
green, blue) that lie in a row across the robot's front, 17 cm nearer the robot than the cube.
Randomizations: the stick's position (x in [-0.10, -0.06], y in [0.20, 0.26]); the cube's (x in [0.08, 0.12],
y in [-0.04, 0.04]); which colour lies left, centre or right.
Variations: the target colour (red, green, blue).
Success (RLBench: the cube is detected on the target): the cube's centre is over the named target (within its
square) and the cube rests on the table.
"""
from __future__ import annotations

import sapien
import torch

from mani_skill.utils.building import actors
from mani_skill.utils.registration import register_env

from tasks.colosseum.base import (ColosseumEnv, build_named_targets, named_target_center, named_target_success,
                                  place, place_named_targets)

STICK_HALF = (0.012, 0.13, 0.012)
CUBE_HALF = 0.02
TARGET_HALF, TARGET_BACK, TARGET_GAP = 0.05, 0.17, 0.12
STICK_X, STICK_Y = (-0.10, -0.06), (0.20, 0.26)
CUBE_X, CUBE_Y = (0.08, 0.12), (-0.04, 0.04)


@register_env("ReachAndDrag-v1", max_episode_steps=400)
class ReachAndDragEnv(ColosseumEnv):
    VARIATION_NAMES = ("red", "green", "blue")
    INSTRUCTION = "use the stick to drag the cube onto the {} target"

    def _load_task_objects(self, options: dict) -> None:
        s = self.object_scale("stick")
        self.stick = actors.build_box(self.scene, half_sizes=[h * s for h in STICK_HALF], color=[0.45, 0.3, 0.15, 1.0],
                                      name="stick", initial_pose=sapien.Pose([-0.08, 0.23, STICK_HALF[2] * s]))
        c = self.object_scale("cube")
        self.cube = actors.build_cube(self.scene, half_size=CUBE_HALF * c, color=[0.9, 0.9, 0.9, 1.0], name="cube",
                                      initial_pose=sapien.Pose([0.1, 0.0, CUBE_HALF * c]))
        self.targets = build_named_targets(self, TARGET_HALF,
                                           [(-0.07, (k - 1) * TARGET_GAP) for k in range(self.NUM_VARIATIONS)])

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        stick = self.uniform_position(env_idx, STICK_X, STICK_Y, STICK_HALF[2] * self.object_scale("stick"))
        place(self.stick, stick)
        cube = self.uniform_position(env_idx, CUBE_X, CUBE_Y, CUBE_HALF * self.object_scale("cube"))
        place(self.cube, cube)
        slots = self.permutation(env_idx, len(self.targets))  # colour k lies in slot [k]
        sideways = (slots - 1).float() * TARGET_GAP
        place_named_targets(self, cube, torch.stack([torch.full_like(sideways, -TARGET_BACK), sideways], dim=2))

    def target_center(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the named target."""
        return named_target_center(self)

    def evaluate(self) -> dict[str, torch.Tensor]:
        return named_target_success(self, self.cube, CUBE_HALF * self.object_scale("cube"), TARGET_HALF)

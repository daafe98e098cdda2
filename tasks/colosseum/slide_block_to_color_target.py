"""SlideBlockToColorTarget-v1 (RLBench ``slide_block_to_color_target``, The Colosseum ``slide_block_to_target``):
slide the block onto the target of the named colour.

A 5 cm block stands on the table with four 10 cm square targets (red, green, blue, yellow) around it, 15 cm away
in front of, behind, left of and right of it.
Randomizations: the block's position (x in [-0.04, 0.04], y in [-0.05, 0.05]); which colour lies in which of the
four directions.
Variations: the target colour (red, green, blue, yellow).
Success (RLBench: the block is detected on the target): the block's centre is over the named target (within its
square) and the block rests on the table.
"""
from __future__ import annotations

import sapien
import torch

from mani_skill.utils.building import actors
from mani_skill.utils.registration import register_env

from tasks.colosseum.base import (ColosseumEnv, build_named_targets, named_target_center, named_target_success,
                                  place, place_named_targets)

BLOCK_HALF = 0.025
TARGET_HALF = 0.05
TARGET_OFFSET = 0.15
DIRECTIONS = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))
BLOCK_X, BLOCK_Y = (-0.04, 0.04), (-0.05, 0.05)


@register_env("SlideBlockToColorTarget-v1", max_episode_steps=300)
class SlideBlockToColorTargetEnv(ColosseumEnv):
    VARIATION_NAMES = ("red", "green", "blue", "yellow")
    INSTRUCTION = "slide the block to {} target"

    def _load_task_objects(self, options: dict) -> None:
        s = self.object_scale("block")
        self.block = actors.build_cube(self.scene, half_size=BLOCK_HALF * s, color=[0.1, 0.1, 0.1, 1.0], name="block",
                                       initial_pose=sapien.Pose([0.0, 0.0, BLOCK_HALF * s]))
        self.targets = build_named_targets(self, TARGET_HALF,
                                           [(0.0, TARGET_OFFSET * (k + 1)) for k in range(self.NUM_VARIATIONS)])

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        centre = self.uniform_position(env_idx, BLOCK_X, BLOCK_Y, BLOCK_HALF * self.object_scale("block"))
        place(self.block, centre)
        if not hasattr(self, "_direction"):
            self._direction = torch.zeros(self.num_envs, len(DIRECTIONS), dtype=torch.long, device=self.device)
        self._direction[env_idx] = self.permutation(env_idx, len(DIRECTIONS))  # colour k lies in direction [k]
        directions = torch.tensor(DIRECTIONS, device=self.device)
        place_named_targets(self, centre, TARGET_OFFSET * directions[self._direction[env_idx]])

    def target_center(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the named target."""
        return named_target_center(self)

    def evaluate(self) -> dict[str, torch.Tensor]:
        return named_target_success(self, self.block, BLOCK_HALF * self.object_scale("block"), TARGET_HALF)

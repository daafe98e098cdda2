"""RearrangeBlock-v1: move the block that is off the patches onto the empty patch, press the button, then move
the block that was not moved (the one that started on a patch) to the centre.

The two blocks look the same, so once both sit on patches only memory tells which one has not been moved yet.
Variations: which of the two patches holds a block at the start (the other block starts at the centre).
The centre and the patches are locating fixtures (``MemoryBenchEnv._locate_blocks``): a moved block comes to
rest exactly on the square it is set down within 3 cm of, so the scene after the cue does not show the path.
Success: latched ``center_block_left``, ``button_pressed`` and ``patch_block_left`` (polled at every physics step),
and at the end the centre block rests on the formerly empty patch, the patch block rests at the centre, and
neither is grasped.
"""
from __future__ import annotations

import torch

from mani_skill.utils.registration import register_env

from tasks.memorybench.base import (BLOCK_DECISION_OFFSETS, MemoryBenchEnv, build_block, build_patch, left_spot,
                                    on_spot, place_blocks, points_on_table, tensor_from_choices)

CENTER_XY = (0.02, 0.10)
PATCH_XY = ((0.02, -0.04), (0.02, 0.24))
PATCH_COLOR = (0.15, 0.3, 0.85, 1)
BLOCK_COLOR = (0.95, 0.5, 0.05, 1)


@register_env("RearrangeBlock-v1", max_episode_steps=1200)
class RearrangeBlockEnv(MemoryBenchEnv):
    NUM_VARIATIONS = len(PATCH_XY)
    DECISION_OFFSETS = BLOCK_DECISION_OFFSETS
    INSTRUCTION = ("Move the block not on the patch to the empty patch, then press the button, "
                   "then move the block that has not been moved off the patch")
    SUBGOALS = ("center_block_left", "button_pressed", "patch_block_left")

    def _load_task_objects(self, options: dict) -> None:
        self.patches = [build_patch(self.scene, f"patch_{i}", PATCH_COLOR, xy, self.object_scale(f"patch_{i}"))
                        for i, xy in enumerate(PATCH_XY)]
        # Identical blocks: their names are for the simulator only, never shown to the policy.
        self.patch_block = build_block(self.scene, "patch_block", BLOCK_COLOR, PATCH_XY[0],
                                       self.block_half("patch_block"))
        self.center_block = build_block(self.scene, "center_block", BLOCK_COLOR, CENTER_XY,
                                        self.block_half("center_block"))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        place_blocks(self.patch_block, self.occupied_patch_xy()[env_idx], self.block_half("patch_block"))
        place_blocks(self.center_block, self.center_xy()[env_idx], self.block_half("center_block"))

    def located_blocks(self) -> list[tuple[str, float]]:
        return [("patch_block", self.block_half("patch_block")), ("center_block", self.block_half("center_block"))]

    def fixture_sites(self) -> torch.Tensor:
        """(num_envs, 3, 2): the centre and both patches locate a block that has been moved."""
        return torch.tensor((CENTER_XY, *PATCH_XY), device=self.device).expand(self.num_envs, -1, -1)

    def occupied_patch_xy(self) -> torch.Tensor:
        """(num_envs, 2) xy of the patch that holds a block at the start."""
        return tensor_from_choices(PATCH_XY, self._variation, self.device)

    def empty_patch_xy(self) -> torch.Tensor:
        return tensor_from_choices(PATCH_XY, 1 - self._variation, self.device)

    def center_xy(self) -> torch.Tensor:
        return torch.tensor(CENTER_XY, device=self.device).expand(self.num_envs, 2)

    def variation_anchors(self) -> torch.Tensor:
        """(num_envs, V, 3): the block's place on each patch (the unmoved block is picked there after the cue)."""
        return points_on_table(PATCH_XY, self.block_half("patch_block"), self.num_envs, self.device)

    def _subgoal_conditions(self) -> dict[str, torch.Tensor]:
        return dict(
            center_block_left=left_spot(self.center_block, self.center_xy()),
            button_pressed=self.button_pressed_now(),
            patch_block_left=left_spot(self.patch_block, self.occupied_patch_xy()),
        )

    def _task_success(self, latched: dict[str, torch.Tensor]) -> torch.Tensor:
        placed = (on_spot(self.center_block, self.empty_patch_xy(), self.block_half("center_block"))
                  & on_spot(self.patch_block, self.center_xy(), self.block_half("patch_block")))
        released = ~(self.agent.is_grasping(self.center_block) | self.agent.is_grasping(self.patch_block))
        return super()._task_success(latched) & placed & released

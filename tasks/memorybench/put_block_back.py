"""PutBlockBack-v1: move the block from its colour patch to the centre, press the button, then put it back.

Once the block sits at the centre, nothing in the scene says which of the four patches it came from.
Variations: which of the four patches holds the block at the start (placed up to ``START_JITTER`` off the patch
centre in x and y, drawn per seed; the same offset in every variation of a seed).
The centre and the patches are locating fixtures (``MemoryBenchEnv._locate_blocks``): once moved, the block
comes to rest exactly on the square it is set down within 3 cm of, so the scene after the cue does not show the
path the block came by. The block's start offset stays until it is moved.
Success: latched ``left_patch``, ``at_center`` and ``button_pressed`` (each polled at every physics step), and at
the end the block rests on its original patch and is not grasped.
"""
from __future__ import annotations

import torch

from mani_skill.utils.registration import register_env

from tasks.memorybench.base import (BLOCK_DECISION_OFFSETS, MemoryBenchEnv, build_block, build_patch, left_spot,
                                    on_spot, place_blocks, points_on_table, tensor_from_choices)

CENTER_XY = (0.02, 0.10)
PATCH_OFFSET = 0.13
PATCH_XY = (
    (CENTER_XY[0] + PATCH_OFFSET, CENTER_XY[1]),
    (CENTER_XY[0], CENTER_XY[1] + PATCH_OFFSET),
    (CENTER_XY[0] - PATCH_OFFSET, CENTER_XY[1]),
    (CENTER_XY[0], CENTER_XY[1] - PATCH_OFFSET),
)
PATCH_COLORS = ((0.85, 0.15, 0.15, 1), (0.15, 0.65, 0.2, 1), (0.15, 0.3, 0.85, 1), (0.9, 0.8, 0.1, 1))
CENTER_COLOR = (0.75, 0.75, 0.75, 1)
BLOCK_COLOR = (0.95, 0.5, 0.05, 1)
# Per-seed offset (m, x and y) of the block from its patch centre at the start. With none, every demo of a variation
# was the same demo. It also varies the pinch grasp's outcome: the Panda's fingers leave a pinched block 0.2 mm to
# one side of the jaws and turned 0.2 degrees, or the mirror of that, chosen by the arm's approach; on patches 1 and 3
# the offset varies the choice from seed to seed, on patches 0 and 2 it does not (measured on 8 seeds; docs/results.md).
START_JITTER = 0.01


@register_env("PutBlockBack-v1", max_episode_steps=1200)
class PutBlockBackEnv(MemoryBenchEnv):
    NUM_VARIATIONS = len(PATCH_XY)
    DECISION_OFFSETS = BLOCK_DECISION_OFFSETS
    INSTRUCTION = ("move the block on the color patch to the center, then press the button, "
                   "and finally move the block back to where it was placed")
    SUBGOALS = ("left_patch", "at_center", "button_pressed")

    def _load_task_objects(self, options: dict) -> None:
        self.patches = [build_patch(self.scene, f"patch_{i}", c, xy, self.object_scale(f"patch_{i}"))
                        for i, (c, xy) in enumerate(zip(PATCH_COLORS, PATCH_XY))]
        self.center_patch = build_patch(self.scene, "center", CENTER_COLOR, CENTER_XY, self.object_scale("center"))
        self.block = build_block(self.scene, "block", BLOCK_COLOR, PATCH_XY[0], self.block_half("block"))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        offset = torch.as_tensor(self._batched_episode_rng[env_idx].uniform(-START_JITTER, START_JITTER, size=2),
                                 dtype=torch.float32, device=self.device)  # (len(env_idx), 2): x, y
        place_blocks(self.block, self.start_patch_xy()[env_idx] + offset, self.block_half("block"))

    def located_blocks(self) -> list[tuple[str, float]]:
        return [("block", self.block_half("block"))]

    def fixture_sites(self) -> torch.Tensor:
        """(num_envs, 5, 2): the centre and the four patches locate the block once it has been moved."""
        return torch.tensor((CENTER_XY, *PATCH_XY), device=self.device).expand(self.num_envs, -1, -1)

    def start_patch_xy(self) -> torch.Tensor:
        """(num_envs, 2) xy of the patch the block started on."""
        return tensor_from_choices(PATCH_XY, self._variation, self.device)

    def center_xy(self) -> torch.Tensor:
        return torch.tensor(CENTER_XY, device=self.device).expand(self.num_envs, 2)

    def variation_anchors(self) -> torch.Tensor:
        """(num_envs, V, 3): the block's place on each patch (where it goes back after the cue)."""
        return points_on_table(PATCH_XY, self.block_half("block"), self.num_envs, self.device)

    def _subgoal_conditions(self) -> dict[str, torch.Tensor]:
        return dict(
            left_patch=left_spot(self.block, self.start_patch_xy()),
            at_center=on_spot(self.block, self.center_xy(), self.block_half("block")),
            button_pressed=self.button_pressed_now(),
        )

    def _task_success(self, latched: dict[str, torch.Tensor]) -> torch.Tensor:
        back_home = on_spot(self.block, self.start_patch_xy(), self.block_half("block"))
        released = ~self.agent.is_grasping(self.block)
        return super()._task_success(latched) & back_home & released

"""Stage 2's memoryless coarse features, computed once per chain transition (``FrozenCoarseFeatures``).

Stage 2 freezes everything that makes the memoryless coarse features of a step: the fused cameras, the point
renderer, the SAM2 encoder and the coarse MVT (``SAM2ActPlus.freeze_for_stage2``). Without augmentation those
features are therefore a function of the stored frame alone, and each process computes a transition's features the
first time one of its windows draws it and keeps them; a window of known transitions then costs only the memory, the
coarse upsampler and their backward. With augmentation every draw moves the scene, so nothing is kept.

A transition's features are computed alone (batch 1), as the step computes them when each process draws one window,
so a run with the store makes the same numbers as one without it. They take about 1 MB per transition at CPU scale
(0.2 MB of tokens, the rest the SAM2 levels the upsampler reads).
"""
from __future__ import annotations

from typing import Sequence

import torch
from tensordict import TensorDict, TensorDictBase

from sam2act_ms.models.mvt import BranchFeatures
from sam2act_ms.models.sam2act_plus import SAM2ActPlus
from trainer.batch import model_batch
from trainer.config import AugmentConfig


class FrozenCoarseFeatures:
    """Per-process store of ``SAM2ActPolicy.coarse_features`` by replay chain index."""

    def __init__(self, plus: SAM2ActPlus, instructions: Sequence[str], augment: AugmentConfig,
                 device: torch.device):
        if augment.enabled:
            raise ValueError("the coarse features of an augmented window differ at every draw: nothing to keep")
        self.plus = plus
        self.instructions = instructions
        self.augment = augment
        self.device = device
        self._store: dict[int, BranchFeatures] = {}

    def __len__(self) -> int:
        return len(self._store)

    def window(self, sample: TensorDictBase, num_windows: int) -> tuple[TensorDict, list[BranchFeatures]]:
        """A flat window sample (W * T,) of the chain buffer -> (the targets as a TensorDict (W, T), the T steps'
        features, each batched over the W windows): what ``SAM2ActPlus.forward_window`` takes."""
        index = sample["index"].reshape(len(sample), -1)[:, 0].tolist()
        for position, i in enumerate(index):
            if i not in self._store:
                self._store[i] = self._compute(sample[position:position + 1])
        window = len(index) // num_windows
        grid = [index[w * window:(w + 1) * window] for w in range(num_windows)]
        features = []
        for t in range(window):
            steps = [self._store[grid[w][t]] for w in range(num_windows)]
            features.append(BranchFeatures(
                tokens=torch.cat([s.tokens for s in steps]),
                skips=tuple(torch.cat(levels) for levels in zip(*(s.skips for s in steps)))))
        targets = TensorDict({"target_pos": sample["target_pos"].float()}, batch_size=[len(index)])
        return targets.unflatten(0, (num_windows, window)).to(self.device), features

    @torch.no_grad()
    def _compute(self, transition: TensorDictBase) -> BranchFeatures:
        policy = self.plus.policy
        batch = model_batch(transition, self.instructions, policy.instructions, policy.cfg, self.augment, None,
                            self.device)
        return policy.coarse_features(batch)[0]


__all__ = ["FrozenCoarseFeatures"]

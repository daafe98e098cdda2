"""Reference policies without learning, for the tables' floor.

``RandomPosePolicy`` ("random pose" in the README): at every keyframe step a gripper pose drawn uniformly from the
table-top layer of the workspace (x, y over the scene bounds' footprint, z from the table top to 0.4 m above it),
pointing down with a uniformly random yaw, and a random gripper open / close and ignore-collision bit. It sees
nothing; each episode's draws are keyed by the episode seed, so an evaluation resumes to the same numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import torch

from sam2act_ms.geometry import DEFAULT_BOUNDS, SceneBounds
from sam2act_ms.models.protocol import KeyframePrediction

NAME = "random"  # ``python -m eval checkpoint=random``
TABLE_LAYER_HEIGHT = 0.4  # m above the table top


@dataclass(frozen=True)
class RandomPoseConfig:
    """Where the random poses are drawn: ``bounds``' footprint, from the table top to ``layer_height`` above it
    (at most the bounds' top)."""

    bounds: SceneBounds = DEFAULT_BOUNDS
    layer_height: float = TABLE_LAYER_HEIGHT  # m


class RandomPosePolicy:
    """Draws its actions (a ``protocol.KeyframePolicy`` without memory); ``reset(seed)`` starts the stream of the
    episode of ``seed``."""

    has_memory = False

    def __init__(self, cfg: RandomPoseConfig = RandomPoseConfig()):
        self.cfg = cfg
        self.lo = np.array([cfg.bounds.lo[0], cfg.bounds.lo[1], 0.0])
        self.hi = np.array([cfg.bounds.hi[0], cfg.bounds.hi[1], min(cfg.bounds.hi[2], cfg.layer_height)])
        self.reset()

    def reset(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng([seed, 7777])

    def clear_memory(self) -> None:
        """Nothing: the baseline keeps no memory."""

    def predict_keyframe(self, obs: Mapping[str, Any], instruction: str) -> KeyframePrediction:
        """One pose, whatever ``obs`` shows (batch 1): position (1, 3) world m, quaternion (1, 4) wxyz (top-down,
        random yaw), gripper_open (1,) bool, ignore_collision (1,) bool, coarse_position (1, 3) NaN (no coarse
        branch)."""
        position = self.rng.uniform(self.lo, self.hi)
        yaw = self.rng.uniform(-math.pi, math.pi)
        # top-down: 180 degrees about x, then the yaw about the world z axis (wxyz)
        quaternion = np.array([0.0, math.cos(yaw / 2), math.sin(yaw / 2), 0.0])
        gripper_open, ignore = self.rng.integers(0, 2, size=2).astype(bool)
        return KeyframePrediction(torch.tensor(position[None], dtype=torch.float32),
                                  torch.tensor(quaternion[None], dtype=torch.float32), torch.tensor([gripper_open]),
                                  torch.tensor([ignore]), torch.full((1, 3), math.nan))


__all__ = ["NAME", "TABLE_LAYER_HEIGHT", "RandomPoseConfig", "RandomPosePolicy"]

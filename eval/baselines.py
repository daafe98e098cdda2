"""Reference policies without learning, for the tables' floor.

``RandomPosePolicy`` ("random pose" in the README): at every keyframe step a gripper pose drawn uniformly from the
table-top layer of the workspace (x, y over the scene bounds' footprint, z from the table top to 0.4 m above it),
pointing down with a uniformly random yaw, and a random gripper open / close and ignore-collision bit. It sees
nothing; each episode's draws are keyed by the episode seed, so an evaluation resumes to the same numbers.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np
import torch
from torch import Tensor

from sam2act_ms.geometry import DEFAULT_BOUNDS, SceneBounds

NAME = "random"  # ``python -m eval --checkpoint random``
TABLE_LAYER_HEIGHT = 0.4  # m above the table top


class RandomPosePolicy:
    """Draws its actions; ``reset()`` starts the stream of episode ``episode_seed`` (the evaluator sets it)."""

    def __init__(self, bounds: SceneBounds = DEFAULT_BOUNDS):
        self.lo = np.array([bounds.lo[0], bounds.lo[1], 0.0])
        self.hi = np.array([bounds.hi[0], bounds.hi[1], min(bounds.hi[2], TABLE_LAYER_HEIGHT)])
        self.episode_seed = 0
        self.rng = np.random.default_rng(0)

    def reset(self) -> None:
        self.rng = np.random.default_rng([self.episode_seed, 7777])

    def predict(self, obs: Mapping[str, Any], instruction: str) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """-> position (1, 3) world m, quaternion (1, 4) wxyz (top-down, random yaw), gripper_open (1,) bool,
        ignore_collision (1,) bool."""
        position = self.rng.uniform(self.lo, self.hi)
        yaw = self.rng.uniform(-math.pi, math.pi)
        # top-down: 180 degrees about x, then the yaw about the world z axis (wxyz)
        quaternion = np.array([0.0, math.cos(yaw / 2), math.sin(yaw / 2), 0.0])
        gripper_open, ignore = self.rng.integers(0, 2, size=2).astype(bool)
        return (torch.tensor(position[None], dtype=torch.float32), torch.tensor(quaternion[None], dtype=torch.float32),
                torch.tensor([gripper_open]), torch.tensor([ignore]))

"""The observation processor: ManiSkill observations -> the policy's input batch, the same for training and acting.

Acting passes one (batched) environment observation and the keyframe step the policy is at; training passes the
replay's stacked observations with each transition's keyframe step. Either way::

    points (N, P, 3) world m, rgb (N, P, 3) [0, 1], valid (N, P) bool    the fused cameras of ``render.cameras``
    proprio (N, 4)                                                       gripper open, two fingers, time
    lang_tokens (N, L, D_text), lang_mask (N, L) bool                    the cached instruction features

as a ``TensorDict`` with batch size (N,). Training adds its targets to it and, when enabled, an SE(3)
augmentation of the scene and the targets together (``augment_scene``).
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import torch
from tensordict import TensorDict
from torch import Tensor

from sam2act_ms.geometry import SceneBounds, fuse_cameras, se3_augment

from .config import ProprioConfig, SAM2ActConfig
from .language import InstructionEmbeddings

MAX_FINGER_JOINT = 0.04  # m, Panda finger joint range [0, 0.04]


def gripper_open_from_fingers(fingers: Tensor, threshold: float = 0.035) -> Tensor:
    """fingers (B, 2) Panda finger joints in m -> (B,) bool: open when both exceed ``threshold``.

    A fully open Panda gripper sits at 0.04 per finger; one closed on an object, or on nothing, is well below 0.035.
    This is RLBench's "open amount above 0.9" read off the joints, with room for ManiSkill's PD settling error.
    """
    return (fingers > threshold).all(dim=-1)


def make_proprio(fingers: Tensor, keyframe_index: int | Tensor, cfg: ProprioConfig) -> Tensor:
    """fingers (B, 2) finger joints (m), keyframe index t -> proprio (B, 4):
    gripper_open, finger 1, finger 2 (clipped to [0, 0.04]), time (1 - t / (T - 1)) * 2 - 1 (T = episode_length)."""
    fingers = fingers.float()
    t = torch.as_tensor(keyframe_index, dtype=torch.float32, device=fingers.device).clamp(0, cfg.episode_length - 1)
    time = (1.0 - t / (cfg.episode_length - 1)) * 2.0 - 1.0
    return torch.cat([
        gripper_open_from_fingers(fingers, cfg.open_threshold).float()[:, None],
        fingers.clamp(0.0, MAX_FINGER_JOINT),
        time.expand(fingers.shape[0]).reshape(-1, 1),
    ], dim=1)


def model_inputs(obs: Mapping[str, Any], keyframe: int | Tensor, instructions: Sequence[str], cfg: SAM2ActConfig,
                 embeddings: InstructionEmbeddings) -> TensorDict:
    """N observations (ManiSkill rgb+depth layout, every leaf (N, ...)) at keyframe step(s) ``keyframe`` (an int,
    or (N,)) with their instructions (N of them, or one for all) -> the input batch (module docstring)."""
    points, rgb, valid = fuse_cameras(obs, cfg.render.cameras)
    n = points.shape[0]
    if len(instructions) not in (1, n):
        raise ValueError(f"{len(instructions)} instructions for {n} observations; give one, or one per observation")
    qpos = torch.as_tensor(obs["agent"]["qpos"])
    lang_tokens, lang_mask = embeddings(list(instructions))
    return TensorDict({
        "points": points, "rgb": rgb, "valid": valid,
        "proprio": make_proprio(qpos[..., 7:9], keyframe, cfg.proprio),
        "lang_tokens": lang_tokens.expand(n, -1, -1), "lang_mask": lang_mask.expand(n, -1),
    }, batch_size=[n])


def augment_scene(batch: TensorDict, cfg: SAM2ActConfig, trans_range: float, yaw_range_deg: float,
                  generator: torch.Generator | None, group_size: int = 1) -> TensorDict:
    """The batch with its scene and targets moved by one random SE(3) transform (translation within
    ±``trans_range`` m, yaw within ±``yaw_range_deg``, kept inside the scene bounds) per ``group_size``
    consecutive samples; in place, returned for chaining."""
    bounds = SceneBounds(lo=cfg.render.scene_lo, hi=cfg.render.scene_hi)
    batch["points"], batch["target_pos"], batch["target_quat"] = se3_augment(
        batch["points"], batch["valid"], batch["target_pos"], batch["target_quat"], bounds, trans_range,
        yaw_range_deg, generator, group_size)
    return batch


__all__ = ["MAX_FINGER_JOINT", "augment_scene", "gripper_open_from_fingers", "make_proprio", "model_inputs"]

"""The trainer's data: the replay of keyframe transitions (``sam2act_ms.data.replay``) and its samples turned into
the policy's training batches."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import torch
from tensordict import TensorDictBase
from torch import Tensor

from sam2act_ms.data.replay import KeyframeReplay, build_replay
from sam2act_ms.geometry import SceneBounds, fuse_cameras, se3_augment
from sam2act_ms.models.config import SAM2ActConfig
from sam2act_ms.models.language import InstructionEmbeddings
from sam2act_ms.models.policy import make_proprio
from sam2act_ms.utils.cli import InputError
from trainer.config import AugmentConfig, DataConfig
from trainer.distributed import Dist


def open_replay(data: DataConfig, cameras: list[str], ctx: Dist) -> KeyframeReplay:
    """Rank 0 builds (or reuses) the memory-mapped replay of ``data.tasks``; then every rank opens the same files
    read-only."""
    if not data.tasks:
        raise InputError("data.tasks is empty; name at least one task, e.g. ReopenDrawer-v1")
    if ctx.is_main:
        build_replay([Path(data.demos) / task for task in data.tasks], data.replay, cameras, data.starts_every,
                     data.episodes_per_task, progress=True)
    ctx.barrier()
    return KeyframeReplay(data.replay)


def model_batch(sample: TensorDictBase, instructions: Sequence[str], embeddings: InstructionEmbeddings,
                cfg: SAM2ActConfig, augment: AugmentConfig, generator: torch.Generator | None,
                device: torch.device, group_size: int = 1) -> dict[str, Tensor]:
    """Replay transitions (N,) -> the batch ``SAM2ActPolicy.compute_loss`` takes (every tensor (N, ...)).

    Fuses the cameras of the model config into a world-frame cloud, applies the augmentation (when enabled, with
    ``generator``), builds the proprio from the finger joints and the keyframe step, and looks up the instruction
    features (``instructions[sample["instruction"]]``). ``group_size`` consecutive samples share one augmentation
    draw.
    """
    points, rgb, valid = fuse_cameras(sample["obs"].to_dict(), cfg.render.cameras)
    target_pos, target_quat = sample["target_pos"].float(), sample["target_quat"].float()
    if augment.enabled:
        bounds = SceneBounds(lo=cfg.render.scene_lo, hi=cfg.render.scene_hi)
        points, target_pos, target_quat = se3_augment(points, valid, target_pos, target_quat, bounds,
                                                      augment.trans_range, augment.yaw_range_deg, generator,
                                                      group_size)
    qpos = torch.as_tensor(sample["obs", "agent", "qpos"])
    proprio = make_proprio(qpos[:, 7:9], torch.as_tensor(sample["keyframe"]), cfg.proprio)
    lang_tokens, lang_mask = embeddings([instructions[i] for i in sample["instruction"].tolist()])
    batch = {"points": points, "rgb": rgb, "valid": valid, "proprio": proprio,
             "lang_tokens": lang_tokens, "lang_mask": lang_mask,
             "target_pos": target_pos, "target_quat": target_quat,
             "gripper_open": torch.as_tensor(sample["gripper_open"]).long(),
             "ignore_collision": torch.as_tensor(sample["ignore_collision"]).long()}
    return {k: v.to(device, non_blocking=True) for k, v in batch.items()}


def window_batch(sample: TensorDictBase, num_windows: int, instructions: Sequence[str],
                 embeddings: InstructionEmbeddings, cfg: SAM2ActConfig, augment: AugmentConfig,
                 generator: torch.Generator | None, device: torch.device) -> dict[str, Tensor]:
    """A flat window sample (W * T,) -> the ``SAM2ActPlus.forward_window`` batch (every tensor (W, T, ...))."""
    group = sample.shape[0] // num_windows if augment.per_window else 1
    flat = model_batch(sample, instructions, embeddings, cfg, augment, generator, device, group)
    return {k: v.unflatten(0, (num_windows, -1)) for k, v in flat.items()}


__all__ = ["model_batch", "open_replay", "window_batch"]

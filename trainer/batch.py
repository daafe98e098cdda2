"""The trainer's data: the replay of keyframe transitions (``sam2act_ms.data.replay``) and its samples turned into
the policy's training batches."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import torch
from tensordict import TensorDict, TensorDictBase

from sam2act_ms.data.replay import build_replay
from sam2act_ms.data.replay_buffers import KeyframeReplay
from sam2act_ms.models.config import SAM2ActConfig
from sam2act_ms.models.language import InstructionEmbeddings
from sam2act_ms.models.inputs import augment_scene, model_inputs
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
                device: torch.device, group_size: int = 1) -> TensorDict:
    """Replay transitions (N,) -> the batch ``SAM2ActPolicy.compute_loss`` takes, a TensorDict (N,).

    The inputs come from the policy's observation processor (``model_inputs``: the fused cameras, the proprio at
    each transition's keyframe step, the features of ``instructions[sample["instruction"]]``); then the targets,
    and the augmentation when enabled (with ``generator``; ``group_size`` consecutive samples share one draw).
    """
    batch = model_inputs(sample["obs"].to_dict(), torch.as_tensor(sample["keyframe"]),
                         [instructions[i] for i in sample["instruction"].tolist()], cfg, embeddings)
    batch.update({"target_pos": sample["target_pos"].float(), "target_quat": sample["target_quat"].float(),
                  "gripper_open": torch.as_tensor(sample["gripper_open"]).long(),
                  "ignore_collision": torch.as_tensor(sample["ignore_collision"]).long()})
    if augment.enabled:
        augment_scene(batch, cfg, augment.trans_range, augment.yaw_range_deg, generator, group_size)
    return batch.to(device, non_blocking=True)


def window_batch(sample: TensorDictBase, num_windows: int, instructions: Sequence[str],
                 embeddings: InstructionEmbeddings, cfg: SAM2ActConfig, augment: AugmentConfig,
                 generator: torch.Generator | None, device: torch.device) -> TensorDict:
    """A flat window sample (W * T,) -> the ``SAM2ActPlus.forward_window`` batch, a TensorDict (W, T)."""
    window = sample.shape[0] // num_windows
    flat = model_batch(sample, instructions, embeddings, cfg, augment, generator, device,
                       window if augment.per_window else 1)
    return flat.unflatten(0, (num_windows, window))  # explicit sizes: TensorDict.unflatten keeps a -1 as is


__all__ = ["model_batch", "open_replay", "window_batch"]

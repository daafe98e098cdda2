"""Optimizer and learning-rate schedule (RVT-2's linear warm-up + cosine), and one optimization step."""
from __future__ import annotations

from typing import Iterable

import torch
from torch import nn
from torch.optim.lr_scheduler import CosineAnnealingLR, LinearLR, LRScheduler, SequentialLR

from sam2act_ms.utils.cli import InputError
from trainer.config import OptimConfig


def build_optimizer(params: Iterable[nn.Parameter], cfg: OptimConfig, global_batch: int, total_steps: int
                    ) -> tuple[torch.optim.Optimizer, LRScheduler]:
    """``cfg.name`` at lr ``lr_per_sample x global_batch``; the lr rises linearly over ``warmup_steps`` from
    lr / warmup_steps, then follows a cosine down to lr x ``min_lr_ratio`` at ``total_steps``."""
    params = [p for p in params if p.requires_grad]
    if not params:
        raise ValueError("nothing to train: no parameter requires grad")
    lr = cfg.lr_per_sample * global_batch
    if cfg.name == "lamb":
        from timm.optim import Lamb

        optimizer: torch.optim.Optimizer = Lamb(params, lr=lr, betas=tuple(cfg.betas), weight_decay=cfg.weight_decay)
    elif cfg.name == "adamw":
        optimizer = torch.optim.AdamW(params, lr=lr, betas=cfg.betas, weight_decay=cfg.weight_decay)
    else:
        raise InputError(f"optim.name={cfg.name!r} is unknown; allowed: lamb, adamw")
    warmup = max(0, min(cfg.warmup_steps, total_steps - 1))
    cosine = CosineAnnealingLR(optimizer, T_max=max(1, total_steps - warmup), eta_min=lr * cfg.min_lr_ratio)
    if warmup == 0:
        return optimizer, cosine
    linear = LinearLR(optimizer, start_factor=1 / warmup, end_factor=1.0, total_iters=max(1, warmup - 1))
    return optimizer, SequentialLR(optimizer, [linear, cosine], milestones=[warmup])


def restore_optimizer(optimizer: torch.optim.Optimizer, scheduler: LRScheduler, optimizer_state: dict,
                      scheduler_state: dict) -> None:
    """Load a checkpoint's optimizer and schedule state."""
    optimizer.load_state_dict(optimizer_state)
    scheduler.load_state_dict(scheduler_state)


def clip_and_step(loss: torch.Tensor, optimizer: torch.optim.Optimizer, scheduler: LRScheduler,
                  params: list[nn.Parameter], grad_clip: float | None) -> float:
    """backward, optional clipping, optimizer and schedule step -> the gradient norm (before clipping)."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    grads = [p.grad for p in params if p.grad is not None]
    norm = torch.nn.utils.get_total_norm(grads)
    if grad_clip is not None:
        torch.nn.utils.clip_grads_with_norm_(params, grad_clip, norm)
    optimizer.step()
    scheduler.step()
    return float(norm)

"""Synthetic training batches for the model tests: a table top with one coloured box per sample."""
from __future__ import annotations

import math

import torch

from sam2act_ms.models import SAM2ActConfig, load_model_config

CPU_CONFIG = "configs/model/sam2act_cpu.yaml"
PAPER_CONFIG = "configs/model/sam2act.yaml"


def cpu_config(*overrides: str) -> SAM2ActConfig:
    return load_model_config(CPU_CONFIG, list(overrides))


def box_scene(center: tuple[float, float, float], half: float = 0.04, spacing: float = 0.01,
              rgb: tuple[float, float, float] = (0.9, 0.2, 0.1)) -> tuple[torch.Tensor, torch.Tensor]:
    """Points (N, 3) and colours (N, 3) of the table top z = 0 (x in [-0.3, 0.4], y in [-0.4, 0.4]) plus the
    top and side faces of an axis-aligned box of half size ``half`` resting on it at ``center`` (x, y)."""
    xs = torch.arange(-0.3, 0.4, spacing)
    ys = torch.arange(-0.4, 0.4, spacing)
    gx, gy = torch.meshgrid(xs, ys, indexing="ij")
    table = torch.stack([gx.flatten(), gy.flatten(), torch.zeros(gx.numel())], dim=-1)
    cx, cy, _ = center
    s = torch.arange(-half, half + 1e-9, spacing / 2)
    a, b = torch.meshgrid(s, s, indexing="ij")
    a, b = a.flatten(), b.flatten()
    z_side = (a + half)  # heights 0 .. 2 * half
    faces = [
        torch.stack([cx + a, cy + b, torch.full_like(a, 2 * half)], -1),  # top
        torch.stack([cx + a, torch.full_like(a, cy - half), z_side], -1),
        torch.stack([cx + a, torch.full_like(a, cy + half), z_side], -1),
        torch.stack([torch.full_like(a, cx - half), cy + b, z_side], -1),
        torch.stack([torch.full_like(a, cx + half), cy + b, z_side], -1),
    ]
    box = torch.cat(faces)
    on_box = (table[:, 0] - cx).abs().le(half) & (table[:, 1] - cy).abs().le(half)
    table = table[~on_box]
    points = torch.cat([table, box])
    colours = torch.cat([torch.tensor([[0.55, 0.45, 0.35]]).expand(len(table), -1),
                         torch.tensor([rgb]).expand(len(box), -1)])
    return points, colours


def synthetic_batch(cfg: SAM2ActConfig, batch_size: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """A batch of ``batch_size`` box scenes whose targets are the box tops, with varied rotations and flags."""
    g = torch.Generator().manual_seed(seed)
    scenes, targets = [], []
    for i in range(batch_size):
        center = (float(torch.empty(1).uniform_(-0.15, 0.25, generator=g)),
                  float(torch.empty(1).uniform_(-0.25, 0.25, generator=g)), 0.0)
        colour = tuple(float(c) for c in torch.rand(3, generator=g))
        scenes.append(box_scene(center, rgb=colour))
        targets.append([center[0], center[1], 0.08 + 0.02 * (i % 3)])  # on the box top or 2 / 4 cm above
    n = max(len(p) for p, _ in scenes)
    points = torch.zeros(batch_size, n, 3)
    rgb = torch.zeros(batch_size, n, 3)
    valid = torch.zeros(batch_size, n, dtype=torch.bool)
    for i, (p, c) in enumerate(scenes):
        points[i, :len(p)], rgb[i, :len(p)], valid[i, :len(p)] = p, c, True
    yaw = torch.rand(batch_size, generator=g) * 2 * math.pi - math.pi
    # gripper pointing down (180 deg about x), then a yaw about z: q = qz(yaw) * qx(pi)
    quat = torch.stack([torch.zeros_like(yaw), torch.cos(yaw / 2), torch.sin(yaw / 2), torch.zeros_like(yaw)], -1)
    lang_len = 9
    return {
        "points": points, "rgb": rgb, "valid": valid,
        "proprio": torch.tensor([[1.0, 0.04, 0.04, 1.0]]).expand(batch_size, -1).clone(),
        "lang_tokens": torch.randn(batch_size, cfg.language.max_tokens, cfg.language.text_dim, generator=g),
        "lang_mask": (torch.arange(cfg.language.max_tokens) < lang_len).expand(batch_size, -1).clone(),
        "target_pos": torch.tensor(targets), "target_quat": quat,
        "gripper_open": torch.arange(batch_size) % 2, "ignore_collision": (torch.arange(batch_size) // 2) % 2,
    }

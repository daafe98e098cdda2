"""Fine-branch action heads (RVT-2 ``rot_ver=1``, ``feat_ver=1``): rotation bins x -> y -> z, gripper, collision.

Features (B, V * 2C): per view, the max over the token map (global) and the token map sampled bilinearly at the
projection of the translation point (local; the ground-truth point in training, the predicted one at inference).
Each rotation axis is an MLP over the normalised features; the y head also gets a sinusoidal embedding of the x bin,
the z head those of the x and y bins (the ground truth, randomly shifted, in training; its own argmax at
inference). One more MLP gives 2 gripper logits (index 1 = open) and 2 collision logits (index 1 = ignore).
RVT-2 normalises with BatchNorm1d; LayerNorm is used here so that training and inference behave the same and a
batch of 1 trains.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F
from torch import Tensor


@dataclass
class ActionLogits:
    rotation: Tensor  # (B, 3, bins) Euler x, y, z
    gripper: Tensor  # (B, 2), index 1 = open
    collision: Tensor  # (B, 2), index 1 = ignore collisions


def mlp(in_dim: int, hidden: int, out_dim: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden // 2), nn.ReLU(),
                         nn.Linear(hidden // 2, out_dim))


def sinusoidal_embedding(index: Tensor, dim: int) -> Tensor:
    """(B,) integer positions -> (B, dim) sin / cos embedding (Transformer positional encoding)."""
    freqs = torch.exp(torch.arange(0, dim, 2, device=index.device, dtype=torch.float32) * (-math.log(1e4) / dim))
    angles = index.float()[:, None] * freqs
    emb = torch.zeros(index.shape[0], dim, device=index.device)
    emb[:, 0::2] = angles.sin()
    emb[:, 1::2] = angles.cos()
    return emb


def sample_local_features(tokens: Tensor, point_uv: Tensor, img_size: int) -> Tensor:
    """tokens (B, V, C, h, h), point_uv (B, V, 2) pixel (col, row) in the S-pixel views -> (B, V, C).

    Pixel centres are at integer coordinates (``geometry.views``), so pixel ``u`` is at ``(u + 0.5) / S`` of the
    image, the same fraction of the token map (``align_corners=False``).
    """
    b, v, c, h, w = tokens.shape
    uv = point_uv.clamp(0.0, img_size - 1.0)
    grid = ((uv + 0.5) * (2.0 / img_size) - 1.0).reshape(b * v, 1, 1, 2)
    local = F.grid_sample(tokens.reshape(b * v, c, h, w), grid, mode="bilinear", align_corners=False)
    return local.view(b, v, c)


class ActionHeads(nn.Module):
    def __init__(self, token_dim: int, num_views: int, num_bins: int):
        super().__init__()
        self.feat_dim = num_views * 2 * token_dim
        hidden = 2 * token_dim
        self.num_bins = num_bins
        self.rot_norm = nn.LayerNorm(self.feat_dim)
        self.rot_x = mlp(self.feat_dim, hidden, num_bins)
        self.rot_y = mlp(self.feat_dim, hidden, num_bins)
        self.rot_z = mlp(self.feat_dim, hidden, num_bins)
        self.gripper_collision = mlp(self.feat_dim, hidden, 4)

    def features(self, tokens: Tensor, point_uv: Tensor, img_size: int) -> Tensor:
        """tokens (B, V, C, h, h), point_uv (B, V, 2) -> (B, V * 2C) global max + local features."""
        global_feat = tokens.amax(dim=(-2, -1))  # (B, V, C)
        local_feat = sample_local_features(tokens, point_uv, img_size)
        return torch.cat([global_feat, local_feat], dim=-1).flatten(1)

    def forward(self, features: Tensor, rot_condition: Tensor | None = None) -> ActionLogits:
        """features (B, F); rot_condition (B, 2) long x, y bins to condition on (teacher forcing) or None
        (autoregressive: each axis conditions on the argmax of the previous ones)."""
        rot_feat = self.rot_norm(features)
        logits_x = self.rot_x(rot_feat)
        bin_x = rot_condition[:, 0] if rot_condition is not None else logits_x.argmax(-1)
        emb_x = sinusoidal_embedding(bin_x, self.feat_dim)
        logits_y = self.rot_y(rot_feat + emb_x)
        bin_y = rot_condition[:, 1] if rot_condition is not None else logits_y.argmax(-1)
        logits_z = self.rot_z(rot_feat + emb_x + sinusoidal_embedding(bin_y, self.feat_dim))
        grip_coll = self.gripper_collision(features)
        return ActionLogits(rotation=torch.stack([logits_x, logits_y, logits_z], dim=1),
                            gripper=grip_coll[:, :2], collision=grip_coll[:, 2:])

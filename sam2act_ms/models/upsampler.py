"""Token map -> translation heatmap: the paper's multi-resolution convex upsampling cascade and RVT-2's single one.

Convex upsampling (RAFT, used by RVT-2): a low-resolution map is refined by 3x3 convs, and every output pixel of the
r-times larger map is a convex combination (softmax weights predicted per pixel) of the 3x3 low-resolution
neighbourhood around it.

Multi-resolution cascade (SAM2Act Fig. 3, h = token grid, C = token channels, paper: h = 16, C = 128, S = 224):

    X1 = LeakyReLU(LN(U(X0)  + P1(L1)))     U: C   -> C/2, h  -> 2h     L1 = SAM2 1/8 level  (2h)
    X2 = LeakyReLU(LN(U(X1)  + P0(L0)))     U: C/2 -> C/4, 2h -> 4h     L0 = SAM2 1/4 level  (4h)
    Y  = U(resize(X2, S / 2))               U: C/4 -> 1,   S/2 -> S     (resize: bilinear, 64 -> 112 at paper scale)

P0, P1 are the 1x1 projections of the SAM2 levels (SAM2's ``conv_s0`` / ``conv_s1``). In SAM2Act they belong to
the unloaded mask decoder, so they stay random and frozen through stage 1 and are shared by both branches; here they
belong to each branch's upsampler and train with it. With ``use_encoder_levels=False`` the cascade runs
without the ``+ P(L)`` terms (Table 6, no multi-resolution inputs).
"""
from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F
from sam2.modeling.sam2_utils import LayerNorm2d
from torch import Tensor


class ConvexUpsample(nn.Module):
    """(N, C_in, h, w) -> (N, C_out, h * ratio, w * ratio)."""

    def __init__(self, in_dim: int, out_dim: int, ratio: int, mask_scale: float = 0.1, hidden_mult: int = 2):
        super().__init__()
        hidden = hidden_mult * in_dim
        self.ratio = ratio
        self.mask_scale = mask_scale
        self.refine = nn.Sequential(
            nn.Conv2d(in_dim, hidden, 3, padding=1), nn.ReLU(inplace=True),
            nn.Conv2d(hidden, hidden, 3, padding=1), nn.ReLU(inplace=True),
            nn.Conv2d(hidden, out_dim, 3, padding=1),
        )
        self.mask = nn.Sequential(
            nn.Conv2d(in_dim, hidden, 3, padding=1), nn.ReLU(inplace=True),
            nn.Conv2d(hidden, ratio * ratio * 9, 1),
        )

    def forward(self, x: Tensor) -> Tensor:
        n, _, h, w = x.shape
        r = self.ratio
        low = self.refine(x)  # (N, C_out, h, w)
        out_dim = low.shape[1]
        weights = (self.mask_scale * self.mask(x)).view(n, 9, r, r, h, w).softmax(dim=1)
        neighbours = F.unfold(low, kernel_size=3, padding=1).view(n, out_dim, 9, h, w)
        # A contraction over the 9 neighbours, not a broadcast product then a sum: the (N, C_out, 9, r, r, h, w)
        # product was the largest tensor of a CPU training step (trainer.bench).
        up = torch.einsum("nkxyhw,nckhw->ncxyhw", weights, neighbours)  # (N, C_out, r, r, h, w)
        return up.permute(0, 1, 4, 2, 5, 3).reshape(n, out_dim, h * r, w * r)


class SingleConvexUpsampler(nn.Module):
    """RVT-2's decoder (Table 6 ablation): one convex upsampler, tokens (N, C, h, h) -> logits (N, 1, S, S)."""

    def __init__(self, token_dim: int, ratio: int, mask_scale: float, hidden_mult: int = 2):
        super().__init__()
        self.up = ConvexUpsample(token_dim, 1, ratio, mask_scale, hidden_mult)

    def forward(self, tokens: Tensor, levels: tuple[Tensor, ...] = ()) -> Tensor:
        return self.up(tokens)


class MultiResUpsampler(nn.Module):
    """The SAM2Act cascade (module docstring): tokens (N, C, h, h) + SAM2 (L0, L1) -> logits (N, 1, S, S)."""

    def __init__(self, token_dim: int, img_size: int, level_dim: int | None, mask_scale: float,
                 hidden_mult: int = 2):
        super().__init__()
        c1, c2 = token_dim // 2, token_dim // 4
        self.img_size = img_size
        self.up1 = ConvexUpsample(token_dim, c1, 2, mask_scale, hidden_mult)
        self.up2 = ConvexUpsample(c1, c2, 2, mask_scale, hidden_mult)
        self.up3 = ConvexUpsample(c2, 1, 2, mask_scale, hidden_mult)
        self.norm1 = LayerNorm2d(c1)
        self.norm2 = LayerNorm2d(c2)
        self.use_levels = level_dim is not None
        if self.use_levels:
            self.level1_proj = nn.Conv2d(level_dim, c1, 1)
            self.level0_proj = nn.Conv2d(level_dim, c2, 1)

    def forward(self, tokens: Tensor, levels: tuple[Tensor, ...] = ()) -> Tensor:
        """tokens (N, C, h, h); levels = (L0 (N, D, 4h, 4h), L1 (N, D, 2h, 2h)) when built with a level_dim."""
        x = self.up1(tokens)
        if self.use_levels:
            x = x + self.level1_proj(levels[1])
        x = F.leaky_relu(self.norm1(x))
        x = self.up2(x)
        if self.use_levels:
            x = x + self.level0_proj(levels[0])
        x = F.leaky_relu(self.norm2(x))
        half = self.img_size // 2
        if x.shape[-1] != half:
            x = F.interpolate(x, size=(half, half), mode="bilinear", align_corners=False)
        return self.up3(x)


def build_upsampler(mode: str, token_dim: int, img_size: int, token_grid: int, level_dim: int | None,
                    mask_scale: float, hidden_mult: int) -> nn.Module:
    """``mode`` "multires" (the cascade; ``level_dim`` None = without the SAM2 inputs) or "single" (RVT-2)."""
    if mode == "multires":
        return MultiResUpsampler(token_dim, img_size, level_dim, mask_scale, hidden_mult)
    if mode == "single":
        return SingleConvexUpsampler(token_dim, img_size // token_grid, mask_scale, hidden_mult)
    raise ValueError(f"upsampler mode {mode!r}; allowed: ('multires', 'single')")

"""The multi-view transformer branch (RVT-2's MVT on SAM2 features), used twice: coarse and fine, own weights.

Token construction, per view and per token of the h x h grid (paper: h = 16, channels 48 + 48 + 32 = 128):

    patchify(10-channel virtual image) (patch_dim) | 1x1 conv of the SAM2 1/16 level (sam_dim) | proprio (proprio_dim)

plus a learned positional embedding on the image tokens. Language tokens (a linear map of the per-token text
features) join only the joint layers. ``depth_per_view`` layers attend within each view, then ``depth_joint`` layers
attend across all views and the language (RVT-2 ``self_cross_ver=1``). The image tokens are mapped back to the token
width and reshaped to per-view maps (B, V, C, h, h): the ``tokens`` the SAM2Act+ memory acts on, and the upsampler
turns into heatmaps. Unlike RVT-2, padded language tokens are masked out of the attention.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F
from torch import Tensor

from .config import SAM2ActConfig
from .heads import ActionHeads
from .upsampler import build_upsampler

NUM_VIEWS = 3
NUM_IMAGE_CHANNELS = 10
NUM_PROPRIO = 4


@dataclass
class BranchFeatures:
    """What ``MVTBranch.encode`` hands to ``decode`` (and the SAM2Act+ memory hook in between)."""

    tokens: Tensor  # (B, V, C, h, h) MVT output token maps
    skips: tuple[Tensor, ...]  # SAM2 (L0 (B, V, D, 4h, 4h), L1 (B, V, D, 2h, 2h)) for the upsampler; () without


class Attention(nn.Module):
    """Multi-head self-attention, (N, T, D) -> (N, T, D), with an optional key mask (N, T) (True = attend)."""

    def __init__(self, dim: int, heads: int, dim_head: int, dropout: float):
        super().__init__()
        self.heads = heads
        self.dropout = dropout
        self.to_qkv = nn.Linear(dim, 3 * heads * dim_head, bias=False)
        self.to_out = nn.Linear(heads * dim_head, dim)

    def forward(self, x: Tensor, key_mask: Tensor | None = None) -> Tensor:
        n, t, _ = x.shape
        q, k, v = self.to_qkv(x).view(n, t, 3, self.heads, -1).permute(2, 0, 3, 1, 4)  # each (N, heads, T, d)
        mask = None if key_mask is None else key_mask[:, None, None, :]
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=mask,
                                             dropout_p=self.dropout if self.training else 0.0)
        return self.to_out(out.transpose(1, 2).reshape(n, t, -1))


class FeedForward(nn.Module):
    """GEGLU feed-forward, (N, T, D) -> (N, T, D)."""

    def __init__(self, dim: int, mult: int):
        super().__init__()
        self.proj_in = nn.Linear(dim, 2 * mult * dim)
        self.proj_out = nn.Linear(mult * dim, dim)

    def forward(self, x: Tensor) -> Tensor:
        value, gate = self.proj_in(x).chunk(2, dim=-1)
        return self.proj_out(value * F.gelu(gate))


class TransformerLayer(nn.Module):
    """Pre-norm attention + feed-forward, both residual."""

    def __init__(self, dim: int, heads: int, dim_head: int, ff_mult: int, dropout: float):
        super().__init__()
        self.attn_norm = nn.LayerNorm(dim)
        self.attn = Attention(dim, heads, dim_head, dropout)
        self.ff_norm = nn.LayerNorm(dim)
        self.ff = FeedForward(dim, ff_mult)

    def forward(self, x: Tensor, key_mask: Tensor | None = None) -> Tensor:
        x = x + self.attn(self.attn_norm(x), key_mask)
        return x + self.ff(self.ff_norm(x))


def conv_block(in_dim: int, out_dim: int, kernel: int) -> nn.Sequential:
    """Conv (stride = kernel) + GroupNorm(4) + LeakyReLU, RVT-2's patchify block."""
    return nn.Sequential(nn.Conv2d(in_dim, out_dim, kernel, stride=kernel), nn.GroupNorm(4, out_dim), nn.LeakyReLU())


def dense_block(in_dim: int, out_dim: int) -> nn.Sequential:
    """Linear + GroupNorm(4) + LeakyReLU on (..., in_dim), RVT-2's DenseBlock."""
    return nn.Sequential(nn.Linear(in_dim, out_dim), _LastDimGroupNorm(out_dim), nn.LeakyReLU())


class _LastDimGroupNorm(nn.GroupNorm):
    """GroupNorm(4) over the last dimension of (..., C)."""

    def __init__(self, channels: int):
        super().__init__(4, channels)

    def forward(self, x: Tensor) -> Tensor:
        return super().forward(x.reshape(-1, x.shape[-1])).view(x.shape)


def trim_padding(lang_tokens: Tensor, lang_mask: Tensor) -> tuple[Tensor, Tensor]:
    """Drop the trailing token positions that are padding in every sample: (B, L, D), (B, L) -> (B, L', D), (B, L').

    Attention over masked keys is exactly attention without them, so this changes nothing but the cost (77 CLIP
    positions hold about 10 real tokens for a typical instruction).
    """
    lang_mask = lang_mask.bool()
    used = lang_mask.any(dim=0).nonzero()
    length = int(used.max()) + 1 if len(used) else 1
    return lang_tokens[:, :length], lang_mask[:, :length]


class MVTBranch(nn.Module):
    """One coarse or fine branch: virtual images (+ SAM2 levels) -> token maps -> translation heatmap logits.

    ``level_dim`` is the SAM2 feature width, None for the RVT-2 baseline without an image encoder. The fine branch
    (``with_heads``) also owns the rotation / gripper / collision heads.
    """

    def __init__(self, cfg: SAM2ActConfig, level_dim: int | None, with_heads: bool):
        super().__init__()
        m = cfg.mvt
        self.token_grid = cfg.token_grid
        self.img_size = cfg.render.img_size
        self.token_dim = m.token_dim
        self.uses_sam = level_dim is not None
        patch_dim = m.patch_dim if self.uses_sam else m.patch_dim + m.sam_dim
        self.patchify = conv_block(NUM_IMAGE_CHANNELS, patch_dim, m.patch_size)
        if self.uses_sam:
            self.sam_fusion = nn.Conv2d(level_dim, m.sam_dim, 1)
        self.proprio_embed = dense_block(NUM_PROPRIO, m.proprio_dim)
        self.lang_embed = dense_block(cfg.language.text_dim, m.token_dim)
        h = self.token_grid
        self.pos_embed = nn.Parameter(torch.randn(1, NUM_VIEWS, m.token_dim, h, h))
        self.proj_in = nn.Linear(m.token_dim, m.attn_dim)
        self.per_view_layers = nn.ModuleList(
            TransformerLayer(m.attn_dim, m.heads, m.dim_head, m.ff_mult, m.dropout) for _ in range(m.depth_per_view))
        self.joint_layers = nn.ModuleList(
            TransformerLayer(m.attn_dim, m.heads, m.dim_head, m.ff_mult, m.dropout) for _ in range(m.depth_joint))
        self.proj_out = nn.Linear(m.attn_dim, m.token_dim)
        u = cfg.upsampler
        self.upsampler = build_upsampler(u.mode, m.token_dim, self.img_size, h,
                                         level_dim if u.use_encoder_levels else None, u.mask_scale, u.hidden_mult)
        self.uses_skips = u.mode == "multires" and u.use_encoder_levels
        self.heads = ActionHeads(m.token_dim, NUM_VIEWS, cfg.heads.rotation_bins) if with_heads else None

    def encode(self, images: Tensor, sam_levels: tuple[Tensor, Tensor, Tensor] | None, proprio: Tensor,
               lang_tokens: Tensor, lang_mask: Tensor) -> BranchFeatures:
        """images (B, V, 10, S, S); sam_levels (L0, L1, L2) each (B, V, D, ., .) or None; proprio (B, 4);
        lang_tokens (B, L, D_text); lang_mask (B, L) bool -> BranchFeatures with tokens (B, V, C, h, h)."""
        b, v, c, s, _ = images.shape
        h = self.token_grid
        if (v, c, s) != (NUM_VIEWS, NUM_IMAGE_CHANNELS, self.img_size):
            raise ValueError(f"images must be (B, {NUM_VIEWS}, {NUM_IMAGE_CHANNELS}, {self.img_size}, "
                             f"{self.img_size}), got {tuple(images.shape)}")
        if self.uses_sam != (sam_levels is not None):
            raise ValueError(f"this branch {'needs' if self.uses_sam else 'takes no'} SAM2 levels")
        parts = [self.patchify(images.flatten(0, 1)).view(b, v, -1, h, h)]
        if sam_levels is not None:
            lowest = sam_levels[2]
            if lowest.shape[-1] != h:
                raise ValueError(f"SAM2 1/16 level is {lowest.shape[-1]}^2, the token grid {h}^2")
            parts.append(self.sam_fusion(lowest.flatten(0, 1)).view(b, v, -1, h, h))
        parts.append(self.proprio_embed(proprio)[:, None, :, None, None].expand(b, v, -1, h, h))
        x = torch.cat(parts, dim=2) + self.pos_embed  # (B, V, C, h, h)

        x = self.proj_in(x.flatten(3).transpose(2, 3))  # (B, V, h*h, D)
        x = x.reshape(b * v, h * h, -1)
        for layer in self.per_view_layers:
            x = layer(x)
        lang_tokens, lang_mask = trim_padding(lang_tokens, lang_mask)
        lang = self.proj_in(self.lang_embed(lang_tokens))  # (B, L', D)
        num_lang = lang.shape[1]
        x = torch.cat([lang, x.view(b, v * h * h, -1)], dim=1)
        key_mask = None
        if not lang_mask.all():
            key_mask = torch.cat([lang_mask, lang_mask.new_ones(b, v * h * h)], dim=1)
        for layer in self.joint_layers:
            x = layer(x, key_mask)
        x = self.proj_out(x[:, num_lang:])  # (B, V*h*h, C)
        tokens = x.view(b, v, h, h, -1).permute(0, 1, 4, 2, 3).contiguous()
        skips = (sam_levels[0], sam_levels[1]) if self.uses_skips else ()
        return BranchFeatures(tokens=tokens, skips=skips)

    def decode(self, feats: BranchFeatures) -> Tensor:
        """-> heatmap logits (B, V, S, S), computed in fp32 (SAM2Act runs its upsampler in fp32 under AMP)."""
        b, v = feats.tokens.shape[:2]
        with torch.autocast(device_type=feats.tokens.device.type, enabled=False):
            logits = self.upsampler(feats.tokens.flatten(0, 1).float(),
                                    tuple(level.flatten(0, 1).float() for level in feats.skips))
        return logits.view(b, v, self.img_size, self.img_size)

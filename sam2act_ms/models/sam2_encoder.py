"""SAM2 Hiera + FPN image encoder (from the ``sam2`` package), official-checkpoint loading, and LoRA on q and v.

The encoder sees the RGB channels of every virtual view, resized to ``input_size`` and ImageNet-normalised (the
statistics the SAM2 weights were trained with; SAM2Act feeds raw [0, 1] RGB, which does not match pretrained
weights). It returns the three FPN levels SAM2Act uses (the 1/32 level is dropped, ``scalp=1``):

    L0 (N, D, S/4, S/4), L1 (N, D, S/8, S/8), L2 (N, D, S/16, S/16), D = the neck width (256 for official sizes).

L2 feeds the MVT tokens; L0 and L1 feed the multi-resolution upsampler.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.nn as nn
import torch.nn.functional as F
from sam2.modeling.backbones.hieradet import Hiera, MultiScaleAttention
from sam2.modeling.backbones.image_encoder import FpnNeck, ImageEncoder
from sam2.modeling.position_encoding import PositionEmbeddingSine
from torch import Tensor

from .config import ENCODER_SIZES, EncoderConfig

log = logging.getLogger(__name__)

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True)
class HieraPreset:
    embed_dim: int
    num_heads: int
    stages: tuple[int, int, int, int]
    global_att_blocks: tuple[int, ...]
    window_spec: tuple[int, int, int, int]
    window_pos_embed_bkg_spatial_size: tuple[int, int]
    neck_dim: int


# The official SAM2.1 image-encoder sizes (configs/sam2.1/sam2.1_hiera_*.yaml), plus a CPU-scale one.
HIERA_PRESETS: dict[str, HieraPreset] = {
    "tiny": HieraPreset(96, 1, (1, 2, 7, 2), (5, 7, 9), (8, 4, 14, 7), (7, 7), 256),
    "small": HieraPreset(96, 1, (1, 2, 11, 2), (7, 10, 13), (8, 4, 14, 7), (7, 7), 256),
    "base_plus": HieraPreset(112, 2, (2, 3, 16, 3), (12, 16, 20), (8, 4, 14, 7), (14, 14), 256),
    "large": HieraPreset(144, 2, (2, 6, 36, 4), (23, 33, 43), (8, 4, 16, 8), (7, 7), 256),
    "cpu": HieraPreset(16, 1, (1, 1, 2, 1), (3,), (8, 4, 4, 2), (4, 4), 64),
}
assert tuple(HIERA_PRESETS) == ENCODER_SIZES


class LoRAQKV(nn.Module):
    """A frozen fused qkv ``nn.Linear`` plus trainable rank-r updates of its q and v parts.

    out = base(x) + [B_q A_q x, 0, B_v A_v x]. A is Kaiming-uniform and B zero, so training starts at the base
    model. Unlike SAM2Act's ``LoRA_SAM2``, the q update covers all of q also in the stage-transition blocks, where
    q is wider than the block input.
    """

    def __init__(self, base: nn.Linear, rank: int):
        super().__init__()
        if base.out_features % 3:
            raise ValueError(f"fused qkv must have 3 x dim outputs, got {base.out_features}")
        self.base = base
        self.dim_out = base.out_features // 3
        self.lora_a_q = nn.Linear(base.in_features, rank, bias=False)
        self.lora_b_q = nn.Linear(rank, self.dim_out, bias=False)
        self.lora_a_v = nn.Linear(base.in_features, rank, bias=False)
        self.lora_b_v = nn.Linear(rank, self.dim_out, bias=False)
        for a in (self.lora_a_q, self.lora_a_v):
            nn.init.kaiming_uniform_(a.weight, a=5**0.5)
        nn.init.zeros_(self.lora_b_q.weight)
        nn.init.zeros_(self.lora_b_v.weight)

    def forward(self, x: Tensor) -> Tensor:
        q_update = self.lora_b_q(self.lora_a_q(x))
        v_update = self.lora_b_v(self.lora_a_v(x))
        return self.base(x) + torch.cat([q_update, torch.zeros_like(q_update), v_update], dim=-1)


class SAM2Encoder(nn.Module):
    """RGB views (N, 3, H, W) in [0, 1] -> (L0, L1, L2) feature levels, see the module docstring."""

    def __init__(self, size: str, input_size: int):
        super().__init__()
        if size not in HIERA_PRESETS:
            raise ValueError(f"encoder size {size!r}; allowed: {tuple(HIERA_PRESETS)}")
        p = HIERA_PRESETS[size]
        if input_size % (4 * p.window_spec[0]):
            raise ValueError(f"encoder.input_size={input_size} must be a multiple of {4 * p.window_spec[0]} for the "
                             f"{size!r} Hiera (its first-stage window of {p.window_spec[0]} tokens at stride 4)")
        self.size = size
        self.input_size = input_size
        trunk = Hiera(embed_dim=p.embed_dim, num_heads=p.num_heads, stages=p.stages,
                      global_att_blocks=p.global_att_blocks, window_spec=p.window_spec,
                      window_pos_embed_bkg_spatial_size=p.window_pos_embed_bkg_spatial_size)
        neck = FpnNeck(position_encoding=PositionEmbeddingSine(p.neck_dim, normalize=True, temperature=10000),
                       d_model=p.neck_dim, backbone_channel_list=trunk.channel_list,
                       fpn_top_down_levels=[2, 3], fpn_interp_model="nearest")
        self.image_encoder = ImageEncoder(trunk, neck, scalp=1)
        self.out_dim = p.neck_dim
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, rgb: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """rgb (N, 3, H, W) in [0, 1] -> L0 (N, D, S/4, S/4), L1 (N, D, S/8, S/8), L2 (N, D, S/16, S/16)."""
        if rgb.dim() != 4 or rgb.shape[1] != 3:
            raise ValueError(f"rgb must be (N, 3, H, W), got {tuple(rgb.shape)}")
        if rgb.shape[-1] != self.input_size or rgb.shape[-2] != self.input_size:
            rgb = F.interpolate(rgb, size=(self.input_size, self.input_size), mode="bilinear", align_corners=False)
        levels = self.image_encoder((rgb - self.mean) / self.std)["backbone_fpn"]
        return tuple(levels)  # type: ignore[return-value]

    def qkv_layers(self) -> list[MultiScaleAttention]:
        return [block.attn for block in self.image_encoder.trunk.blocks]

    def add_lora(self, rank: int) -> None:
        """Freeze every encoder weight and add rank-``rank`` LoRA to q and v of every Hiera block."""
        if rank < 1:
            raise ValueError(f"encoder.lora_rank must be >= 1, got {rank}")
        self.requires_grad_(False)
        for attn in self.qkv_layers():
            if isinstance(attn.qkv, LoRAQKV):
                raise RuntimeError("LoRA is already applied to this encoder")
            attn.qkv = LoRAQKV(attn.qkv, rank)


def load_sam2_checkpoint(encoder: SAM2Encoder, path: str | Path) -> None:
    """Load the ``image_encoder.*`` weights of an official SAM2 / SAM2.1 checkpoint (``{"model": state_dict}``).

    Every encoder weight must be present with the right shape, else ValueError says which keys are missing,
    unexpected or mis-shaped, and which encoder size the checkpoint looks like. Call before ``add_lora``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"SAM2 checkpoint not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means "not a torch checkpoint"
        raise ValueError(f"{path} is not a PyTorch checkpoint readable with torch.load: {exc}") from exc
    if not isinstance(ckpt, dict) or not isinstance(ckpt.get("model"), dict):
        found = sorted(ckpt)[:5] if isinstance(ckpt, dict) else type(ckpt).__name__
        raise ValueError(f"{path} is not an official SAM2 checkpoint: expected a dict with a 'model' state dict "
                         f"holding 'image_encoder.*' keys, found {found}")
    prefix = "image_encoder."
    weights = {k[len(prefix):]: v for k, v in ckpt["model"].items() if k.startswith(prefix)}
    if not weights:
        raise ValueError(f"{path}: its 'model' state dict has no '{prefix}*' keys "
                         f"(first keys: {sorted(ckpt['model'])[:5]})")
    expected = encoder.image_encoder.state_dict()
    missing = sorted(set(expected) - set(weights))
    unexpected = sorted(set(weights) - set(expected))
    mis_shaped = sorted(k for k in set(expected) & set(weights) if expected[k].shape != weights[k].shape)
    if missing or unexpected or mis_shaped:
        guess = _guess_size(weights)
        raise ValueError(
            f"{path} does not match the {encoder.size!r} SAM2 encoder "
            f"(the checkpoint looks like {guess!r}): {len(missing)} missing keys {missing[:3]}, "
            f"{len(unexpected)} unexpected keys {unexpected[:3]}, {len(mis_shaped)} mis-shaped "
            f"{[(k, tuple(weights[k].shape), tuple(expected[k].shape)) for k in mis_shaped[:3]]}; "
            f"set encoder.size to match the checkpoint")
    encoder.image_encoder.load_state_dict(weights, strict=True)
    log.info("loaded SAM2 %s image encoder from %s (%d tensors)", encoder.size, path, len(weights))


def _guess_size(weights: dict[str, Tensor]) -> str:
    embed = weights.get("trunk.patch_embed.proj.weight")
    if embed is None:
        return "unknown"
    num_blocks = len({k.split(".")[2] for k in weights if k.startswith("trunk.blocks.")})
    for name, p in HIERA_PRESETS.items():
        if p.embed_dim == embed.shape[0] and sum(p.stages) == num_blocks:
            return name
    return f"embed_dim={embed.shape[0]}, {num_blocks} blocks"


def build_encoder(cfg: EncoderConfig) -> SAM2Encoder:
    """The encoder with its checkpoint loaded and its fine-tuning mode applied (see ``EncoderConfig.finetune``)."""
    encoder = SAM2Encoder(cfg.size, cfg.input_size)
    if cfg.checkpoint:
        load_sam2_checkpoint(encoder, cfg.checkpoint)
    mode = cfg.finetune
    if mode == "auto":
        mode = "lora" if cfg.checkpoint else "full"
    if mode in ("lora", "frozen") and not cfg.checkpoint:
        log.warning("encoder.finetune=%s without encoder.checkpoint: the frozen SAM2 weights stay random", mode)
    if mode == "lora":
        encoder.add_lora(cfg.lora_rank)
    elif mode == "frozen":
        encoder.requires_grad_(False)
    log.info("SAM2 encoder %s at %d px, finetune=%s, %d trainable / %d parameters", cfg.size, cfg.input_size, mode,
             sum(p.numel() for p in encoder.parameters() if p.requires_grad),
             sum(p.numel() for p in encoder.parameters()))
    return encoder

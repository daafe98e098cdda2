"""Dataclass configs of the SAM2Act policy; ``configs/model/sam2act.yaml`` and ``sam2act_cpu.yaml`` fill them.

The ablation switches of the paper's Table 6 are plain fields:

================================================  ===========================================================
variant                                           config
================================================  ===========================================================
SAM2Act (default)                                 ``upsampler.mode: multires``, ``upsampler.use_encoder_levels: true``
original RVT-2 single convex upsampling           ``upsampler.mode: single``
no multi-resolution inputs to the upsampler       ``upsampler.use_encoder_levels: false``
no SAM2 encoder (the RVT-2 baseline)              ``encoder.enabled: false`` + ``upsampler.mode: single``
================================================  ===========================================================
"""
from __future__ import annotations

from dataclasses import dataclass, field

from sam2act_ms.utils.cli import InputError
from sam2act_ms.utils.config import from_dict, load_config

ENCODER_SIZES = ("tiny", "small", "base_plus", "large", "cpu")
FINETUNE_MODES = ("auto", "lora", "full", "frozen")
UPSAMPLER_MODES = ("multires", "single")


@dataclass
class RenderConfig:
    """Point cloud -> virtual views, for both branches."""

    img_size: int = 224  # pixels per side of each of the 3 virtual views
    splat_radius: int = 2  # pixels (RVT-2: 0.012 of the 2-unit screen, a ~5 px kernel at 224)
    cameras: tuple[str, ...] = ("front", "left_shoulder", "right_shoulder", "wrist")  # fused by ``predict``
    scene_lo: tuple[float, float, float] = (-0.45, -0.50, -0.02)  # world metres, a 1 m cube
    scene_hi: tuple[float, float, float] = (0.55, 0.50, 0.98)
    zoom_scale: float = 4.0  # the fine cube is 1/zoom_scale of the coarse one (25 cm for a 1 m workspace)
    fine_center_noise: float = 0.1  # cube units: training re-centres the fine views on target + U(-n, n) per axis
    heatmap_sigma: float = 1.5  # pixels, the Gaussian target of the heatmap loss
    grid_size: int | None = None  # candidates per axis for heatmap -> 3D; None = img_size like RVT-2


@dataclass
class EncoderConfig:
    """The SAM2 Hiera image encoder with its FPN neck, shared by the coarse and fine branches."""

    enabled: bool = True  # False: no image encoder at all, the RVT-2 baseline of Table 6
    size: str = "base_plus"  # one of ENCODER_SIZES; "cpu" is a small custom Hiera for CPU training
    input_size: int = 256  # the RGB of every view is resized to this; its 1/16 level must equal the token grid
    checkpoint: str | None = None  # a local official SAM2 / SAM2.1 checkpoint (keys ``model/image_encoder.*``)
    finetune: str = "auto"  # auto (= lora with a checkpoint, else full) | lora | full | frozen
    lora_rank: int = 16


@dataclass
class MVTConfig:
    """The multi-view transformer of each branch (RVT-2's, on SAM2 + virtual-image tokens)."""

    patch_size: int = 14  # img_size / patch_size tokens per side and view
    patch_dim: int = 48  # channels of the patchified 10-channel virtual image
    sam_dim: int = 48  # channels of the projected SAM2 lowest-resolution level (given to patch_dim without encoder)
    proprio_dim: int = 32  # channels of the proprio embedding broadcast to every token
    attn_dim: int = 512
    heads: int = 8
    dim_head: int = 64
    depth_per_view: int = 4  # layers that attend within each view
    depth_joint: int = 4  # layers that attend across all views and the language tokens
    ff_mult: int = 4  # GEGLU feed-forward width multiplier
    dropout: float = 0.1  # attention-weight dropout

    @property
    def token_dim(self) -> int:
        """Channels of an MVT token before and after attention (128 at paper scale)."""
        return self.patch_dim + self.sam_dim + self.proprio_dim


@dataclass
class UpsamplerConfig:
    """Token map (h x h) -> translation heatmap logits (img_size x img_size) per view."""

    mode: str = "multires"  # multires: the paper's cascade of 3 convex upsamplers; single: RVT-2's one x patch_size
    use_encoder_levels: bool = True  # multires only: add the SAM2 levels E^l after each upsampler (X = LN(U(X) + E))
    mask_scale: float = 0.1  # convex-combination logits are scaled by this (RAFT / RVT-2)
    hidden_mult: int = 2  # width of each convex upsampler's convs, x its input channels (RVT-2: 2)


@dataclass
class HeadsConfig:
    """Fine-branch action heads: rotation (autoregressive Euler bins), gripper, ignore-collision."""

    rotation_bins: int = 72  # per Euler axis (5 degrees)
    teacher_shift: int = 2  # training conditions y on x (z on x, y) with GT bins shifted by U{-shift..shift}


@dataclass
class LanguageConfig:
    """Per-token instruction features (computed once per instruction and cached, never in the training loop)."""

    clip_checkpoint: str | None = None  # local open_clip RN50 weights: CLIP per-token features (D = 512) as the paper
    max_tokens: int = 77  # tokens per instruction after padding (CLIP's context length)
    cache_dir: str | None = None  # optional on-disk cache of the embeddings

    @property
    def text_dim(self) -> int:
        """Width of the per-token features: CLIP RN50 512, MiniLM-L6 384."""
        return 512 if self.clip_checkpoint else 384


@dataclass
class ProprioConfig:
    """The 4 proprio values: gripper_open, two finger joints (clipped to [0, 0.04]), time (1 - t / (T - 1)) * 2 - 1."""

    episode_length: int = 25  # T, the maximum number of keyframes (RLBench / RVT-2: 25)
    open_threshold: float = 0.035  # m; the gripper counts as open when both finger joints exceed this


@dataclass
class LossConfig:
    """Weights of the loss terms (all 1, as RVT-2 / SAM2Act)."""

    coarse_heatmap: float = 1.0
    fine_heatmap: float = 1.0
    rotation: float = 1.0  # applied to each of the x, y, z bin cross-entropies
    gripper: float = 1.0
    collision: float = 1.0


@dataclass
class SAM2ActConfig:
    render: RenderConfig = field(default_factory=RenderConfig)
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    mvt: MVTConfig = field(default_factory=MVTConfig)
    upsampler: UpsamplerConfig = field(default_factory=UpsamplerConfig)
    heads: HeadsConfig = field(default_factory=HeadsConfig)
    language: LanguageConfig = field(default_factory=LanguageConfig)
    proprio: ProprioConfig = field(default_factory=ProprioConfig)
    loss: LossConfig = field(default_factory=LossConfig)

    @property
    def token_grid(self) -> int:
        """Tokens per side of each view (16 at paper scale)."""
        return self.render.img_size // self.mvt.patch_size

    def validate(self) -> None:
        """Raise InputError (a ValueError) naming the first inconsistent value."""
        r, e, m, u = self.render, self.encoder, self.mvt, self.upsampler
        if r.img_size % m.patch_size:
            raise InputError(f"render.img_size={r.img_size} must be a multiple of mvt.patch_size={m.patch_size}")
        if e.size not in ENCODER_SIZES:
            raise InputError(f"encoder.size={e.size!r}; allowed: {ENCODER_SIZES}")
        if e.finetune not in FINETUNE_MODES:
            raise InputError(f"encoder.finetune={e.finetune!r}; allowed: {FINETUNE_MODES}")
        if u.mode not in UPSAMPLER_MODES:
            raise InputError(f"upsampler.mode={u.mode!r}; allowed: {UPSAMPLER_MODES}")
        if e.enabled and e.input_size != 16 * self.token_grid:
            raise InputError(
                f"encoder.input_size={e.input_size} must be 16 x the token grid ({self.token_grid} = render.img_size "
                f"{r.img_size} / mvt.patch_size {m.patch_size}), i.e. {16 * self.token_grid}, so that the SAM2 "
                "1/16 level lines up with the MVT tokens")
        if not e.enabled and u.mode == "multires" and u.use_encoder_levels:
            raise InputError("encoder.enabled=false leaves no SAM2 levels for the multi-resolution upsampler: set "
                             "upsampler.mode=single (the RVT-2 baseline) or upsampler.use_encoder_levels=false")
        if u.mode == "multires":
            if m.token_dim % 4:
                raise InputError(f"mvt.token_dim={m.token_dim} must be divisible by 4 for the multires upsampler")
            if r.img_size % 2 or r.img_size // 2 < 4 * self.token_grid:
                raise InputError(f"render.img_size={r.img_size} must be even and >= 8 x the token grid "
                                 f"({self.token_grid}) for the multires upsampler (16 -> 32 -> 64 -> img_size)")
        for name in ("patch_dim", "sam_dim", "proprio_dim"):
            if getattr(m, name) % 4:
                raise InputError(f"mvt.{name}={getattr(m, name)} must be divisible by 4 (GroupNorm with 4 groups)")
        if r.zoom_scale <= 1.0:
            raise InputError(f"render.zoom_scale={r.zoom_scale} must be > 1")
        if not 0.0 <= r.fine_center_noise * r.zoom_scale < 1.0:
            raise InputError(f"render.fine_center_noise={r.fine_center_noise} x zoom_scale must be in [0, 1) so the "
                             "target stays inside the fine views")
        if u.hidden_mult < 1:
            raise InputError(f"upsampler.hidden_mult={u.hidden_mult} must be >= 1")
        if self.heads.rotation_bins < 2 or 360 % self.heads.rotation_bins:
            raise InputError(f"heads.rotation_bins={self.heads.rotation_bins} must divide 360")
        if self.proprio.episode_length < 2:
            raise InputError(f"proprio.episode_length={self.proprio.episode_length} must be >= 2")


def load_model_config(path: str, overrides: list[str] | None = None) -> SAM2ActConfig:
    """Read a model YAML (``configs/model/*.yaml``) with ``a.b=value`` overrides, validated."""
    cfg = load_config(SAM2ActConfig, path, overrides)
    cfg.validate()
    return cfg


def model_config_from_dict(data: dict) -> SAM2ActConfig:
    """Build and validate a config from a nested dict (e.g. the ``model:`` section of a trainer config)."""
    cfg = from_dict(SAM2ActConfig, data)
    cfg.validate()
    return cfg

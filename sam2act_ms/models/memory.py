"""SAM2Act+ memory on the coarse branch: memory encoder, memory attention and a per-view FIFO memory bank.

The memory acts on the per-view MVT output token map ``(B, V, C, h, w)`` of the coarse branch, just before
the multi-resolution upsampler (paper §4.2, Algorithm 1, Appendix A):

* ``CoarseMemory.encode`` turns the memoryless token map of a step plus that step's predicted translation
  heatmap into one memory per view ``(B, V, mem_dim, h, w)`` (SAM2 ``MemoryEncoder``: heatmap conv
  downsampler, element-wise add to a 1x1 projection of the tokens, ConvNeXt fuser, 1x1 to ``mem_dim``).
* ``MemoryBank`` keeps one FIFO queue per view of the ``num_maskmem`` most recent memories, oldest first.
* ``CoarseMemory.condition`` runs SAM2 ``MemoryAttention`` per view (self-attention, cross-attention to that
  view's memories, MLP; 2D RoPE in both attentions plus sinusoidal positional embeddings) and returns the
  memory-conditioned token map. With an empty bank it returns its input unchanged (the same tensor).

The SAM2 modules are configured here, not re-implemented.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch.nn.init import trunc_normal_

from sam2.modeling.memory_attention import MemoryAttention, MemoryAttentionLayer
from sam2.modeling.memory_encoder import CXBlock, Fuser, MaskDownSampler, MemoryEncoder
from sam2.modeling.position_encoding import PositionEmbeddingSine
from sam2.modeling.sam.transformer import RoPEAttention

# The memory encoder sees the heatmap as SAM2 sees a mask: a map in [0, 1] scaled to [-10, 10]
# (SAM2 sigmoid_scale_for_mem_enc=20, sigmoid_bias_for_mem_enc=-10).
MASK_SCALE = 20.0
MASK_BIAS = -10.0


@dataclass
class MemoryConfig:
    """SAM2Act+ memory settings. Defaults are paper scale (the attention width is the MVT token width)."""

    num_layers: int = 4  # memory-attention layers
    mem_dim: int = 64  # memory feature width (kv_in_dim of the cross-attention)
    num_maskmem: int = 9  # FIFO capacity per view: memories of the 9 previous keyframes
    num_heads: int = 1
    dim_feedforward: int = 2048
    dropout: float = 0.1
    rope_theta: float = 10000.0
    # The heatmap is resized to (h, w) * mask_stride and brought to the token grid by log2(mask_stride)
    # stride-2 3x3 convs (16 at paper scale: 256^2 -> 16^2).
    mask_stride: int = 16
    fuser_layers: int = 2  # ConvNeXt blocks in the fuser
    fuser_kernel: int = 7
    # Stage-2 window length (consecutive keyframes unrolled with gradients through the memories), per task.
    window_per_task: dict[str, int] = field(
        default_factory=lambda: {"ReopenDrawer-v1": 8, "PutBlockBack-v1": 10, "RearrangeBlock-v1": 10}
    )
    default_window: int = 10

    def window_for(self, task: str) -> int:
        """Stage-2 window length for ``task`` (``default_window`` when the task is not listed)."""
        return self.window_per_task.get(task, self.default_window)

    def __post_init__(self) -> None:
        for name in ("num_layers", "mem_dim", "num_maskmem", "num_heads", "dim_feedforward", "fuser_layers",
                     "default_window"):
            if getattr(self, name) < 1:
                raise ValueError(f"memory.{name} must be >= 1, got {getattr(self, name)}")
        if self.mask_stride < 1 or self.mask_stride & (self.mask_stride - 1):
            raise ValueError(f"memory.mask_stride must be a power of two >= 1, got {self.mask_stride}")
        if self.fuser_kernel % 2 == 0:
            raise ValueError(f"memory.fuser_kernel must be odd, got {self.fuser_kernel}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"memory.dropout must be in [0, 1), got {self.dropout}")
        if self.mem_dim % 4:
            raise ValueError(f"memory.mem_dim must be a multiple of 4 (sine PE), got {self.mem_dim}")
        bad = {k: v for k, v in self.window_per_task.items() if not isinstance(v, int) or v < 1}
        if bad:
            raise ValueError(f"memory.window_per_task values must be ints >= 1, got {bad}")


class MemoryBank:
    """One FIFO queue per view holding the ``capacity`` most recent memories, oldest first.

    Entries are ``(B, mem_dim, h, w)`` tensors, kept with their autograd graph so that stage-2 training can
    back-propagate through the memories of a whole window. A plain container, not an ``nn.Module``: it holds
    episode state, never weights, and is not saved in checkpoints.
    """

    def __init__(self, num_views: int, capacity: int) -> None:
        if num_views < 1 or capacity < 1:
            raise ValueError(f"MemoryBank needs num_views >= 1 and capacity >= 1, got {num_views}, {capacity}")
        self.num_views = num_views
        self.capacity = capacity
        self._queues: list[deque[Tensor]] = [deque(maxlen=capacity) for _ in range(num_views)]

    def push(self, memories: Tensor) -> None:
        """Append one memory per view; ``memories`` is ``(B, V, mem_dim, h, w)``. Drops the oldest when full."""
        if memories.ndim != 5 or memories.shape[1] != self.num_views:
            raise ValueError(f"memories must be (B, {self.num_views}, mem_dim, h, w), got {tuple(memories.shape)}")
        for view, queue in enumerate(self._queues):
            entry = memories[:, view]
            if queue and queue[-1].shape != entry.shape:
                raise ValueError(
                    f"view {view}: new memory {tuple(entry.shape)} does not match stored {tuple(queue[-1].shape)}; "
                    "clear the bank between episodes of different batch size or resolution")
            queue.append(entry)

    def memories(self, view: int) -> list[Tensor]:
        """The stored memories of ``view``, oldest to newest, each ``(B, mem_dim, h, w)``."""
        return list(self._queues[self._check_view(view)])

    def num_entries(self, view: int) -> int:
        return len(self._queues[self._check_view(view)])

    def is_empty(self) -> bool:
        return all(len(q) == 0 for q in self._queues)

    def clear(self, view: int | None = None) -> None:
        """Forget the memories of one view, or of every view when ``view`` is None."""
        if view is None:
            for queue in self._queues:
                queue.clear()
        else:
            self._queues[self._check_view(view)].clear()

    def _check_view(self, view: int) -> int:
        if not 0 <= view < self.num_views:
            raise IndexError(f"view {view} out of range; the bank has views 0..{self.num_views - 1}")
        return view


class CoarseMemory(nn.Module):
    """Memory encoder, memory attention and temporal embeddings for a ``(B, V, C, h, w)`` token map.

    ``token_dim`` is the MVT output width C (the attention width, 128 at paper scale); ``token_grid`` is
    ``(h, w)`` of the token map (16x16 at paper scale), which fixes the RoPE grid.
    """

    def __init__(self, cfg: MemoryConfig, token_dim: int, token_grid: tuple[int, int]) -> None:
        super().__init__()
        h, w = token_grid
        head_dim, rem = divmod(token_dim, cfg.num_heads)
        if rem or head_dim % 4:
            raise ValueError(
                f"token_dim {token_dim} / num_heads {cfg.num_heads} must be a whole multiple of 4 (2D RoPE)")
        if token_dim % 4:
            raise ValueError(f"token_dim must be a multiple of 4 (sine PE), got {token_dim}")
        self.cfg = cfg
        self.token_dim = token_dim
        self.token_grid = (h, w)

        def rope_attention(kv_in_dim: int | None, k_repeat: bool) -> RoPEAttention:
            return RoPEAttention(
                embedding_dim=token_dim, num_heads=cfg.num_heads, downsample_rate=1, dropout=cfg.dropout,
                kv_in_dim=kv_in_dim, rope_theta=cfg.rope_theta, rope_k_repeat=k_repeat,
                feat_sizes=(w, h),  # RoPE flattens row-major with x fastest, like Tensor.flatten(-2)
            )

        layer = MemoryAttentionLayer(
            activation="relu", d_model=token_dim, dim_feedforward=cfg.dim_feedforward, dropout=cfg.dropout,
            self_attention=rope_attention(None, k_repeat=False),
            cross_attention=rope_attention(cfg.mem_dim, k_repeat=True),
            pos_enc_at_attn=False, pos_enc_at_cross_attn_keys=True, pos_enc_at_cross_attn_queries=False,
        )
        self.attention = MemoryAttention(
            d_model=token_dim, pos_enc_at_input=True, layer=layer, num_layers=cfg.num_layers, batch_first=True)

        cx_block = CXBlock(dim=token_dim, kernel_size=cfg.fuser_kernel, padding=cfg.fuser_kernel // 2,
                           layer_scale_init_value=1e-6, use_dwconv=True)
        self.encoder = MemoryEncoder(
            out_dim=cfg.mem_dim, in_dim=token_dim,
            mask_downsampler=MaskDownSampler(embed_dim=token_dim, kernel_size=3, stride=2, padding=1,
                                             total_stride=cfg.mask_stride),
            fuser=Fuser(cx_block, num_layers=cfg.fuser_layers),
            position_encoding=PositionEmbeddingSine(num_pos_feats=cfg.mem_dim, normalize=True, warmup_cache=False),
        )
        # temporal_pos[a - 1] marks a memory written a steps ago (a = 1 is the newest).
        self.temporal_pos = nn.Parameter(torch.zeros(cfg.num_maskmem, cfg.mem_dim))
        trunc_normal_(self.temporal_pos, std=0.02)

        grid = torch.zeros(1, 1, h, w)
        query_pos = PositionEmbeddingSine(num_pos_feats=token_dim, normalize=True, warmup_cache=False)(grid)
        memory_pos = self.encoder.position_encoding(grid)
        self.register_buffer("query_pos", query_pos.flatten(2)[0].T.contiguous(), persistent=False)  # (hw, C)
        self.register_buffer("memory_pos", memory_pos.flatten(2)[0].T.contiguous(), persistent=False)  # (hw, Cm)

    def new_bank(self, num_views: int) -> MemoryBank:
        return MemoryBank(num_views, self.cfg.num_maskmem)

    def encode(self, tokens: Tensor, heatmap_logits: Tensor) -> Tensor:
        """Memories of one step: ``(B, V, C, h, w)`` memoryless tokens + ``(B, V, H, W)`` heatmap logits
        -> ``(B, V, mem_dim, h, w)``."""
        b, v, c, h, w = self._check_tokens(tokens)
        if heatmap_logits.ndim != 4 or heatmap_logits.shape[:2] != (b, v):
            raise ValueError(f"heatmap_logits must be ({b}, {v}, H, W), got {tuple(heatmap_logits.shape)}")
        masks = heatmap_mask(heatmap_logits.flatten(0, 1)[:, None],
                             (h * self.cfg.mask_stride, w * self.cfg.mask_stride))
        out = self.encoder(tokens.flatten(0, 1), masks.to(tokens.dtype), skip_mask_sigmoid=True)
        return out["vision_features"].unflatten(0, (b, v))

    def condition(self, tokens: Tensor, bank: MemoryBank) -> Tensor:
        """Memory-conditioned ``(B, V, C, h, w)`` tokens; each view attends only to its own memories.

        Returns ``tokens`` itself when the bank is empty; a view with no memories keeps its tokens.
        """
        b, v, c, h, w = self._check_tokens(tokens)
        if bank.num_views != v:
            raise ValueError(f"bank has {bank.num_views} views, tokens have {v}")
        if bank.is_empty():
            return tokens
        views_out = list(tokens.unbind(1))
        counts = [bank.num_entries(i) for i in range(v)]
        for n in sorted(set(counts) - {0}):
            views = [i for i in range(v) if counts[i] == n]
            # Views with the same number of memories run as one batch: (B * Vg) sequences.
            curr = tokens[:, views].flatten(0, 1).flatten(2).permute(2, 0, 1)  # (hw, B*Vg, C)
            mem = torch.stack([torch.stack(bank.memories(i), 1) for i in views], 1)  # (B, Vg, n, Cm, h, w)
            if mem.shape[0] != b or mem.shape[-2:] != (h, w):
                raise ValueError(f"stored memories {tuple(mem.shape)} do not match tokens {tuple(tokens.shape)}; "
                                 "clear the bank at episode start")
            mem = mem.flatten(0, 1).flatten(3).permute(1, 3, 0, 2).flatten(0, 1)  # (n*hw, B*Vg, Cm), frame-major
            ages = torch.arange(n, 0, -1, device=tokens.device) - 1  # oldest first: n-1, ..., 0
            mem_pos = self.memory_pos[None] + self.temporal_pos[ages][:, None]  # (n, hw, Cm)
            mem_pos = mem_pos.flatten(0, 1)[:, None].expand(-1, mem.shape[1], -1)
            curr_pos = self.query_pos[:, None].expand(-1, curr.shape[1], -1)
            out = self.attention(curr=curr, memory=mem.to(curr.dtype), curr_pos=curr_pos.to(curr.dtype),
                                 memory_pos=mem_pos.to(curr.dtype))  # (hw, B*Vg, C)
            out = out.permute(1, 2, 0).reshape(b, len(views), c, h, w)
            for j, i in enumerate(views):
                views_out[i] = out[:, j]
        return torch.stack(views_out, 1)

    def _check_tokens(self, tokens: Tensor) -> tuple[int, int, int, int, int]:
        if tokens.ndim != 5 or tokens.shape[2] != self.token_dim or tuple(tokens.shape[-2:]) != self.token_grid:
            raise ValueError(f"tokens must be (B, V, {self.token_dim}, {self.token_grid[0]}, {self.token_grid[1]}), "
                             f"got {tuple(tokens.shape)}")
        return tuple(tokens.shape)  # type: ignore[return-value]


def heatmap_mask(logits: Tensor, size: tuple[int, int]) -> Tensor:
    """Heatmap logits ``(N, 1, H, W)`` -> memory-encoder mask input ``(N, 1, *size)`` in [-10, 10].

    The translation heatmap is trained with a softmax over the pixels of a view, so its logits are only
    defined up to a per-view constant and a sigmoid of them (SAM2's mask path) would be arbitrary. The
    softmax probability divided by its peak is shift-invariant and in [0, 1]: 1 at the predicted point,
    spread out where the prediction is uncertain.
    """
    prob = logits.flatten(1).softmax(-1).view_as(logits)
    prob = prob / prob.amax(dim=(-2, -1), keepdim=True)
    if tuple(prob.shape[-2:]) != tuple(size):
        prob = F.interpolate(prob, size=size, mode="bilinear", align_corners=False)
    return prob * MASK_SCALE + MASK_BIAS


__all__ = ["MemoryConfig", "MemoryBank", "CoarseMemory", "heatmap_mask", "MASK_SCALE", "MASK_BIAS"]

"""SAM2Act+: a SAM2Act policy whose coarse branch carries a per-view memory of the previous keyframes.

One coarse step (paper Algorithm 1), B samples, V = 3 views:

    feats   = coarse.encode(views)                                     tokens (B, V, C, h, h), memoryless
    tokens  = memory attention(feats.tokens, this view's bank)         identity while the bank is empty
    logits  = coarse.decode(tokens)                                    (B, V, S, S)
    bank   <- memory encoder(feats.tokens, logits)                     (B, V, mem_dim, h, h), FIFO per view

Stage 2 (``freeze_for_stage2`` + ``forward_window``): the SAM2 encoder (LoRA included), the coarse MVT and the whole
fine branch are frozen; the memory modules and the coarse upsampler (with its SAM2-level projections) train on
windows of consecutive keyframes, unrolled in order with gradients through the memories. The loss is the coarse
heatmap cross-entropy only: the fine branch is not run. At inference the bank lives across the keyframe steps of an
episode (``reset()`` clears it) and rotation / gripper / collision come from the stage-1 fine branch.

Window batch: the policy's training batch as a TensorDict of batch size (B, T), a window axis after the batch
axis, e.g. ``points (B, T, N, 3)``, ``proprio (B, T, 4)``, ``lang_tokens (B, T, L, D_text)``, ``target_pos (B, T, 3)``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import torch
from tensordict import TensorDictBase
from torch import Tensor, nn

from sam2act_ms.utils.cli import InputError
from sam2act_ms.utils.config import apply_overrides, from_dict, load_yaml

from .config import SAM2ActConfig
from .memory import CoarseMemory, MemoryConfig
from .mvt import NUM_VIEWS, BranchFeatures
from .policy import CoarseOutput, SAM2ActPolicy, build_policy, eval_mode
from .protocol import KeyframePrediction


@dataclass
class SAM2ActPlusConfig(SAM2ActConfig):
    """The SAM2Act config plus the memory settings (``configs/model/sam2act_plus*.yaml``)."""

    memory: MemoryConfig = field(default_factory=MemoryConfig)

    def validate(self) -> None:
        super().validate()
        dim, heads = self.mvt.token_dim, self.memory.num_heads
        if dim % heads or (dim // heads) % 4:
            raise InputError(f"mvt.token_dim={dim} / memory.num_heads={heads} must be a whole multiple of 4 "
                             "(2D RoPE in the memory attention)")


def load_plus_config(path: str | Path, overrides: list[str] | None = None) -> SAM2ActPlusConfig:
    """Read a SAM2Act+ YAML with ``a.b=value`` overrides, validated. The SAM2Act+ YAMLs start with
    ``base: sam2act*.yaml``, so they extend the SAM2Act ones instead of copying them."""
    return plus_config_from_dict(apply_overrides(load_yaml(path), overrides or []))


def plus_config_from_dict(data: dict[str, Any]) -> SAM2ActPlusConfig:
    """Build and validate a SAM2Act+ config from a nested dict (e.g. the ``model:`` section of a trainer config)."""
    cfg = from_dict(SAM2ActPlusConfig, data)
    cfg.validate()
    return cfg


class SAM2ActPlus(nn.Module):
    """``policy`` (a SAM2Act network, usually stage-1 trained) + coarse-branch memory. Module docstring: the steps;
    a ``protocol.KeyframePolicy`` with memory."""

    has_memory = True

    def __init__(self, policy: SAM2ActPolicy, cfg: MemoryConfig):
        super().__init__()
        self.policy = policy
        grid = policy.cfg.token_grid
        self.memory = CoarseMemory(cfg, token_dim=policy.coarse.token_dim, token_grid=(grid, grid))
        self.bank = self.memory.new_bank(NUM_VIEWS)

    # ----------------------------------------------------------------------------------------------- coarse step
    def forward_coarse(self, batch: Mapping[str, Tensor]) -> CoarseOutput:
        """One keyframe step of the coarse branch with the memory (``memory_step`` on the memoryless features).
        ``CoarseOutput.feats`` are the memoryless features, ``heatmap_logits`` (B, V, S, S) the memory-conditioned
        prediction."""
        feats, scene = self.policy.coarse_features(batch)
        return CoarseOutput(feats=feats, heatmap_logits=self.memory_step(feats), scene=scene,
                            locator=self.policy.locate)

    def memory_step(self, feats: BranchFeatures) -> Tensor:
        """Memoryless coarse features of one step -> memory-conditioned heatmap logits (B, V, S, S): reads the
        bank, decodes, then writes this step's memory. The stored memory keeps its graph, so a loss on later steps
        back-propagates into this one."""
        tokens = self.memory.condition(feats.tokens, self.bank)
        logits = self.policy.coarse.decode(dataclasses.replace(feats, tokens=tokens))
        self.bank.push(self.memory.encode(feats.tokens, logits))
        return logits

    @property
    def cfg(self) -> SAM2ActConfig:
        """The wrapped network's config (a ``SAM2ActPlusConfig`` when built by ``build_sam2act_plus``)."""
        return self.policy.cfg

    def reset(self, seed: int = 0) -> None:
        """Start of an episode (``seed`` is not used): empty memory bank, time feature back to keyframe 0."""
        self.bank.clear()
        self.policy.reset(seed)

    def clear_memory(self) -> None:
        """Empty the memory bank; the time feature stays."""
        self.bank.clear()

    # ----------------------------------------------------------------------------------------------- stage 2
    def freeze_for_stage2(self) -> None:
        """Train only the memory and the coarse upsampler (its SAM2-level projections included); freeze the rest."""
        self.requires_grad_(False)
        self.memory.requires_grad_(True)
        self.policy.coarse.upsampler.requires_grad_(True)

    def stage2_parameters(self) -> Iterator[nn.Parameter]:
        """The parameters ``freeze_for_stage2`` leaves trainable (what the stage-2 optimizer gets)."""
        return (p for p in self.parameters() if p.requires_grad)

    def forward_window(self, window_batch: TensorDictBase, features: Sequence[BranchFeatures] | None = None
                       ) -> tuple[Tensor, dict[str, float]]:
        """Unroll a window of T consecutive keyframes (a TensorDict of batch size (B, T)) in order from an empty bank.
        ``features``: the T steps' memoryless coarse features (``SAM2ActPolicy.coarse_features``, each batched over
        B), when computed beforehand (stage 2 freezes what makes them); ``window_batch`` then needs only
        ``target_pos``.
        -> loss (the coarse-heatmap CE averaged over the T steps), metrics (floats: ``loss``,
        ``coarse_heatmap_first`` / ``coarse_heatmap_last`` of the first and last step).
        """
        if not isinstance(window_batch, TensorDictBase) or window_batch.batch_dims != 2:
            size = tuple(window_batch.batch_size) if isinstance(window_batch, TensorDictBase) else None
            raise ValueError(f"the window batch must be a TensorDict of batch size (B, T), got "
                             f"{type(window_batch).__name__} of batch size {size}")
        steps = window_batch.batch_size[1]
        if features is not None and len(features) != steps:
            raise ValueError(f"features has {len(features)} steps, the window {steps}")
        self.bank.clear()
        try:
            losses = []
            for t in range(steps):
                step = window_batch[:, t]
                feats = self.policy.coarse_features(step)[0] if features is None else features[t]
                losses.append(self.policy.coarse_heatmap_loss(self.memory_step(feats), step))
        finally:
            self.bank.clear()  # the stored memories hold the window's graph
        loss = torch.stack(losses).mean()
        metrics = {"loss": loss.item(), "coarse_heatmap_first": losses[0].item(),
                   "coarse_heatmap_last": losses[-1].item()}
        return loss, metrics

    forward = forward_window  # so the stage-2 trainer can call (and DDP can wrap) the module itself

    # ----------------------------------------------------------------------------------------------- acting
    @torch.no_grad()
    def predict_keyframe(self, obs: Mapping[str, Any], instruction: str) -> KeyframePrediction:
        """``SAM2ActPolicy.predict_keyframe`` with the memory-conditioned coarse step: the bank keeps this step's
        memory for the next steps of the episode."""
        with eval_mode(self):
            return self.policy.predict_keyframe(obs, instruction, coarse_step=self.forward_coarse)


def build_sam2act_plus(cfg: SAM2ActPlusConfig) -> SAM2ActPlus:
    return SAM2ActPlus(build_policy(cfg), cfg.memory)


__all__ = ["SAM2ActPlus", "SAM2ActPlusConfig", "build_sam2act_plus", "load_plus_config", "plus_config_from_dict"]

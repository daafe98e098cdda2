"""SAM2Act: a shared SAM2 image encoder, a coarse and a fine multi-view transformer branch, and the action heads.

One training step (``compute_loss``), B samples:

    scene   = crop + normalise the fused point cloud into the [-1, 1]^3 cube          (B, N, 3)
    coarse  = render 3 views -> SAM2 levels -> coarse MVT -> heatmaps                 (B, 3, S, S)
    center  = target + U(-0.1, 0.1)^3 (training) or the coarse heatmaps' 3D argmax    (B, 3)
    fine    = zoom x4 around center -> render -> SAM2 -> fine MVT -> heatmaps         (B, 3, S, S)
    heads   = fine tokens at the (target / predicted) fine point -> rotation bins, gripper, collision
    loss    = CE(coarse heatmaps) + CE(fine heatmaps) + CE(rot x, y, z) + CE(gripper) + CE(collision)
              (the heatmap terms are soft-target CEs minus the targets' entropy, see ``heatmap_cross_entropy``)

Batch (the data layer builds it; augmentation happens before the model)::

    points (B, N, 3) world m, rgb (B, N, 3) [0, 1], valid (B, N) bool, proprio (B, 4),
    lang_tokens (B, L, D_text), lang_mask (B, L) bool,
    target_pos (B, 3) world m, target_quat (B, 4) wxyz, gripper_open (B,) long, ignore_collision (B,) long
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import logging
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Mapping

import torch
import torch.nn as nn
import torch.nn.functional as F
from tensordict import TensorDict
from torch import Tensor

from sam2act_ms.geometry import (CubeNormalizer, HeatmapTo3D, OrthoRenderer, SceneBounds, crop_to_bounds,
                                 gaussian_heatmaps, project_to_views, zoom_in, zoom_out)
from sam2act_ms.geometry.rotation import bins_to_quaternion, quaternion_to_bins

from sam2act_ms.data.episode import map_nested

from .config import SAM2ActConfig
from .inputs import model_inputs
from .language import InstructionEmbeddings
from .mvt import BranchFeatures, MVTBranch
from .protocol import KeyframePrediction
from .sam2_encoder import SAM2Encoder, build_encoder

log = logging.getLogger(__name__)

INPUT_KEYS = ("points", "rgb", "valid", "proprio", "lang_tokens", "lang_mask")
TARGET_KEYS = ("target_pos", "target_quat", "gripper_open", "ignore_collision")


@dataclass
class Scene:
    """The cropped point cloud in cube coordinates."""

    points: Tensor  # (B, N, 3) cube coords
    rgb: Tensor  # (B, N, 3) [0, 1]
    valid: Tensor  # (B, N) bool: a depth hit inside the scene bounds


@dataclass
class CoarseOutput:
    feats: BranchFeatures  # memoryless coarse features (SAM2Act+ decodes memory-conditioned tokens)
    heatmap_logits: Tensor  # (B, V, S, S)
    scene: Scene
    locator: Callable[[Tensor], Tensor] = dataclasses.field(repr=False)  # heatmap logits -> (B, 3) cube point

    @functools.cached_property
    def point_cube(self) -> Tensor:
        """(B, 3) cube coords of the coarse heatmaps' best 3D point (computed on first access, no gradient)."""
        return self.locator(self.heatmap_logits.detach())


def heatmap_cross_entropy(logits: Tensor, target: Tensor) -> Tensor:
    """Soft-target cross-entropy over the pixels of each view, minus the target's entropy; mean over views and batch.

    logits (B, V, H, W), target (B, V, H, W) with every view summing to 1 -> scalar. Subtracting the (constant)
    entropy makes this KL(target || softmax(logits)): the same gradients as RVT-2's cross-entropy, but 0 at a perfect
    fit instead of the target's entropy (about 3.6 nats for sigma = 1.5 px), so loss curves read the same at any
    sigma or resolution.
    """
    target = target.flatten(2)
    log_probs = F.log_softmax(logits.float().flatten(2), dim=-1)
    return (torch.xlogy(target, target) - target * log_probs).sum(-1).mean()


@contextlib.contextmanager
def eval_mode(module: nn.Module) -> Iterator[None]:
    """``module`` in eval mode inside, its own train/eval mode back after."""
    was_training = module.training
    module.eval()
    try:
        yield
    finally:
        module.train(was_training)


class SAM2ActPolicy(nn.Module):
    """SAM2Act (module docstring); a ``protocol.KeyframePolicy`` without memory."""

    has_memory = False

    def __init__(self, cfg: SAM2ActConfig):
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        self.encoder: SAM2Encoder | None = build_encoder(cfg.encoder) if cfg.encoder.enabled else None
        level_dim = self.encoder.out_dim if self.encoder is not None else None
        self.coarse = MVTBranch(cfg, level_dim, with_heads=False)
        self.fine = MVTBranch(cfg, level_dim, with_heads=True)
        r = cfg.render
        self.normalizer = CubeNormalizer(SceneBounds(lo=r.scene_lo, hi=r.scene_hi))
        self.renderer = OrthoRenderer(r.img_size, r.splat_radius)
        self.locate = HeatmapTo3D(r.img_size, r.grid_size)
        self.instructions = InstructionEmbeddings(cfg.language)
        self.keyframe_index = 0

    # ----------------------------------------------------------------------------------------------- stages
    def prepare_scene(self, batch: Mapping[str, Tensor]) -> Scene:
        points = batch["points"].float()
        valid = crop_to_bounds(points, batch["valid"].bool(), self.normalizer.bounds)
        return Scene(self.normalizer.to_cube(points), batch["rgb"].float(), valid)

    def render(self, points_cube: Tensor, rgb: Tensor, valid: Tensor) -> Tensor:
        """(B, N, 3) cube points -> virtual images (B, V, 10, S, S); points outside the cube are not drawn."""
        return self.renderer.render(points_cube, rgb, valid)

    def encode_images(self, images: Tensor) -> tuple[Tensor, Tensor, Tensor] | None:
        """images (B, V, 10, S, S) -> SAM2 levels (L0, L1, L2), each (B, V, D, ., .), of the RGB channels 3:6."""
        if self.encoder is None:
            return None
        b, v = images.shape[:2]
        levels = self.encoder(images[:, :, 3:6].flatten(0, 1))
        return tuple(level.view(b, v, *level.shape[1:]) for level in levels)  # type: ignore[return-value]

    def render_coarse(self, batch: Mapping[str, Tensor]) -> tuple[Tensor, Scene]:
        """-> coarse virtual images (B, V, 10, S, S) and the cube-frame scene they were rendered from."""
        _check_batch(batch, INPUT_KEYS)
        scene = self.prepare_scene(batch)
        return self.render(scene.points, scene.rgb, scene.valid), scene

    def coarse_features(self, batch: Mapping[str, Tensor]) -> tuple[BranchFeatures, Scene]:
        """The coarse branch up to its decoder: memoryless features (tokens (B, V, C, h, h) and SAM2 skips) and
        the cube-frame scene. SAM2Act+ conditions the tokens on its memory before decoding them."""
        images, scene = self.render_coarse(batch)
        feats = self.coarse.encode(images, self.encode_images(images), batch["proprio"].float(),
                                   batch["lang_tokens"].float(), batch["lang_mask"])
        return feats, scene

    def forward_coarse(self, batch: Mapping[str, Tensor]) -> CoarseOutput:
        """Coarse branch: ``coarse_features``, then the decoder."""
        feats, scene = self.coarse_features(batch)
        return CoarseOutput(feats=feats, heatmap_logits=self.coarse.decode(feats), scene=scene, locator=self.locate)

    def forward(self, batch: Mapping[str, Tensor], use_targets: bool | None = None,
                coarse: CoarseOutput | None = None) -> dict[str, Tensor]:
        """Coarse + fine forward. With targets (default: in training mode) the fine views centre on the target
        (plus noise in training mode) and the heads are teacher-forced at the target; without, everything follows
        the policy's own predictions and the decoded action is returned too. ``coarse``: a coarse output computed
        beforehand for this batch (SAM2Act+ passes its memory-conditioned one), else the coarse branch runs here.

        Returns coarse_logits / fine_logits (B, V, S, S), fine_center (B, 3) cube, rotation_logits (B, 3, bins),
        gripper_logits, collision_logits (B, 2); without targets also position (B, 3) world, quaternion (B, 4) wxyz,
        gripper_open, ignore_collision (B,) bool and coarse_position (B, 3) world (the coarse point = fine_center).
        """
        use_targets = self.training if use_targets is None else use_targets
        if use_targets:
            _check_batch(batch, TARGET_KEYS)
        r, bins = self.cfg.render, self.cfg.heads.rotation_bins
        coarse = self.forward_coarse(batch) if coarse is None else coarse
        scene = coarse.scene
        if use_targets:
            target_cube = self.target_cube(batch)
            center = target_cube
            if self.training and r.fine_center_noise > 0:
                center = center + (torch.rand_like(center) * 2 - 1) * r.fine_center_noise
        else:
            center = coarse.point_cube

        fine_images = self.render(zoom_in(scene.points, center, r.zoom_scale), scene.rgb, scene.valid)
        fine_feats = self.fine.encode(fine_images, self.encode_images(fine_images), batch["proprio"].float(),
                                      batch["lang_tokens"].float(), batch["lang_mask"])
        fine_logits = self.fine.decode(fine_feats)
        if use_targets:
            fine_point = zoom_in(target_cube, center, r.zoom_scale)
            rot_condition = self._teacher_bins(batch["target_quat"])
        else:
            fine_point = self.locate(fine_logits.detach())
            rot_condition = None
        point_uv = project_to_views(fine_point[:, None], r.img_size)[:, 0]  # (B, V, 2)
        heads = self.fine.heads(self.fine.heads.features(fine_feats.tokens, point_uv, r.img_size), rot_condition)
        out = {"coarse_logits": coarse.heatmap_logits, "fine_logits": fine_logits, "fine_center": center,
               "fine_point": fine_point, "rotation_logits": heads.rotation, "gripper_logits": heads.gripper,
               "collision_logits": heads.collision}
        if not use_targets:
            # the fine views reach past the workspace near its faces: keep the action inside the scene bounds
            point = zoom_out(fine_point, center, r.zoom_scale).clamp(-1.0, 1.0)
            out["position"] = self.normalizer.to_world(point)
            out["quaternion"] = bins_to_quaternion(heads.rotation.argmax(-1), bins)
            out["gripper_open"] = heads.gripper.argmax(-1) == 1
            out["ignore_collision"] = heads.collision.argmax(-1) == 1
            out["coarse_position"] = self.normalizer.to_world(center)
        return out

    # ----------------------------------------------------------------------------------------------- losses
    def target_cube(self, batch: Mapping[str, Tensor]) -> Tensor:
        """(B, 3) the target position in cube coords; ValueError if outside the scene bounds."""
        target = self.normalizer.to_cube(batch["target_pos"].float())
        outside = (target.abs() > 1.0).any(dim=-1)
        if outside.any():
            raise ValueError(f"target_pos {batch['target_pos'][outside].tolist()} lies outside the scene bounds "
                             f"lo={self.normalizer.bounds.lo}, hi={self.normalizer.bounds.hi}")
        return target

    def coarse_heatmap_loss(self, logits: Tensor, batch: Mapping[str, Tensor]) -> Tensor:
        """Soft-target CE of coarse heatmap logits (B, V, S, S) against Gaussians at the batch's target_pos."""
        r = self.cfg.render
        return heatmap_cross_entropy(logits, gaussian_heatmaps(self.target_cube(batch), r.img_size, r.heatmap_sigma))

    def _teacher_bins(self, target_quat: Tensor) -> Tensor:
        """(B, 2) x, y rotation bins to condition the y / z heads on: GT, shifted by U{-s..s} in training."""
        bins = self.cfg.heads.rotation_bins
        gt = quaternion_to_bins(target_quat.float(), bins)[:, :2]
        shift = self.cfg.heads.teacher_shift
        if self.training and shift > 0:
            gt = (gt + torch.randint(-shift, shift + 1, gt.shape, device=gt.device)) % bins
        return gt

    def compute_loss(self, batch: Mapping[str, Tensor]) -> tuple[Tensor, dict[str, float]]:
        """-> total loss, per-term metrics (floats). Teacher-forced at the targets in both train and eval mode."""
        r, w, bins = self.cfg.render, self.cfg.loss, self.cfg.heads.rotation_bins
        out = self(batch, use_targets=True)
        coarse = self.coarse_heatmap_loss(out["coarse_logits"], batch)
        fine = heatmap_cross_entropy(out["fine_logits"],
                                     gaussian_heatmaps(out["fine_point"], r.img_size, r.heatmap_sigma))
        rot_target = quaternion_to_bins(batch["target_quat"].float(), bins)  # (B, 3)
        rot_logits = out["rotation_logits"].float()
        rot_terms = [F.cross_entropy(rot_logits[:, i], rot_target[:, i]) for i in range(3)]
        gripper = F.cross_entropy(out["gripper_logits"].float(), batch["gripper_open"].long())
        collision = F.cross_entropy(out["collision_logits"].float(), batch["ignore_collision"].long())
        total = (w.coarse_heatmap * coarse + w.fine_heatmap * fine + w.rotation * sum(rot_terms)
                 + w.gripper * gripper + w.collision * collision)
        with torch.no_grad():
            rot_acc = (rot_logits.argmax(-1) == rot_target).float().mean()
        metrics = {"loss": total.item(), "coarse_heatmap": coarse.item(), "fine_heatmap": fine.item(),
                   "rot_x": rot_terms[0].item(), "rot_y": rot_terms[1].item(), "rot_z": rot_terms[2].item(),
                   "gripper": gripper.item(), "collision": collision.item(), "rot_bin_accuracy": rot_acc.item()}
        return total, metrics

    # ----------------------------------------------------------------------------------------------- acting
    def reset(self, seed: int = 0) -> None:
        """Start of an episode (``seed`` is not used: the policy is deterministic): the time feature restarts at
        keyframe 0."""
        self.keyframe_index = 0

    def clear_memory(self) -> None:
        """Nothing: SAM2Act keeps no memory."""

    @torch.no_grad()
    def predict_keyframe(self, obs: Mapping[str, Any], instruction: str,
                         coarse_step: Callable[[dict[str, Tensor]], CoarseOutput] | None = None
                         ) -> KeyframePrediction:
        """One keyframe step (``protocol.KeyframePolicy``). ``coarse_step(batch)``: the coarse branch to act with
        (SAM2Act+ passes its memory-conditioned step); by default the policy's own."""
        batch = self.batch_from_obs(obs, instruction, next(self.parameters()).device)
        with eval_mode(self):
            out = self(batch, use_targets=False, coarse=None if coarse_step is None else coarse_step(batch))
        self.keyframe_index += 1
        return KeyframePrediction.from_output(out)

    def batch_from_obs(self, obs: Mapping[str, Any], instruction: str, device: torch.device) -> TensorDict:
        """The model-input part of a batch from a ManiSkill observation at the current keyframe index
        (``inputs.model_inputs``, as training builds it from the replay), the observation moved to ``device`` first
        (the point cloud is fused there)."""
        obs = map_nested(dict(obs), lambda x: torch.as_tensor(x, device=device))
        return model_inputs(obs, self.keyframe_index, [instruction], self.cfg, self.instructions).to(device)


def _check_batch(batch: Mapping[str, Tensor], keys: tuple[str, ...]) -> None:
    missing = [k for k in keys if k not in batch]
    if missing:
        raise KeyError(f"batch is missing {missing}; it has {sorted(batch)}")


def build_policy(cfg: SAM2ActConfig) -> SAM2ActPolicy:
    policy = SAM2ActPolicy(cfg)
    counts = parameter_counts(policy)
    log.info("SAM2Act policy: %s", ", ".join(f"{k} {v / 1e6:.2f}M" for k, v in counts.items()))
    return policy


def parameter_counts(policy: SAM2ActPolicy) -> dict[str, int]:
    """Parameters per part: encoder (all / trainable), coarse, fine (with heads), heads, total, trainable."""
    def count(module: nn.Module | None, trainable_only: bool = False) -> int:
        if module is None:
            return 0
        return sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only)

    return {
        "encoder": count(policy.encoder), "encoder_trainable": count(policy.encoder, True),
        "coarse": count(policy.coarse), "fine": count(policy.fine), "heads": count(policy.fine.heads),
        "total": count(policy), "trainable": count(policy, True),
    }

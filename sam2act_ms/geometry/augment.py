"""SE(3) training augmentation of a world-frame point cloud together with its target gripper pose (RVT-2 style:
random translation plus a yaw about the target position, applied identically to the cloud and the target)."""
from __future__ import annotations

import math

import torch
from torch import Tensor

from .pointcloud import DEFAULT_BOUNDS, SceneBounds
from .rotation import quat_multiply, yaw_matrix, yaw_quaternion


def se3_augment(points: Tensor, valid: Tensor, target_pos: Tensor, target_quat: Tensor,
                bounds: SceneBounds = DEFAULT_BOUNDS, trans_range: float = 0.125, yaw_range_deg: float = 45.0,
                generator: torch.Generator | None = None, group_size: int = 1) -> tuple[Tensor, Tensor, Tensor]:
    """Perturb each group of ``group_size`` consecutive samples (cloud and target) by one random rigid motion.

    Args:
        points: (B, N, 3) world metres; valid: (B, N) bool, invalid points are returned unchanged.
        target_pos: (B, 3) world metres; target_quat: (B, 4) wxyz.
        trans_range: translation is uniform in ``+-trans_range * (hi - lo)`` per axis (+-12.5 cm for the 1 m cube),
            then reduced so the group's moved targets stay inside ``bounds`` (its clouds get the same shift).
        yaw_range_deg: yaw uniform in ``+-yaw_range_deg`` about the vertical axis through the group's first target.
        generator: optional ``torch.Generator`` for reproducible draws (any device).
        group_size: samples that share one draw, e.g. the steps of a stage-2 window, so the scenes a memory
            holds stay aligned with each other; B must be a multiple of it. 1: a draw per sample.

    Returns:
        (points, target_pos, target_quat) moved, the quaternion with w >= 0. Re-crop the cloud afterwards
        (``crop_to_bounds``): points near the bounds may leave them.
    """
    batch = points.shape[0]
    if points.dim() != 3 or points.shape[-1] != 3 or valid.shape != points.shape[:2]:
        raise ValueError(f"need points (B, N, 3) and valid (B, N), got {tuple(points.shape)}, {tuple(valid.shape)}")
    if target_pos.shape != (batch, 3) or target_quat.shape != (batch, 4):
        raise ValueError(f"need target_pos (B, 3) and target_quat (B, 4) with B = {batch}, "
                         f"got {tuple(target_pos.shape)}, {tuple(target_quat.shape)}")
    if trans_range < 0 or yaw_range_deg < 0:
        raise ValueError(f"ranges must be >= 0, got trans_range={trans_range}, yaw_range_deg={yaw_range_deg}")
    if group_size < 1 or batch % group_size:
        raise ValueError(f"group_size={group_size} must be >= 1 and divide the batch size {batch}")
    groups = batch // group_size
    draw_device = generator.device if generator is not None else points.device
    uniform = torch.rand(groups, 4, generator=generator, device=draw_device).to(points.device, points.dtype) * 2 - 1
    lo, hi = bounds.tensors(points)
    yaw = uniform[:, 3] * math.radians(yaw_range_deg)
    rotation = yaw_matrix(yaw)  # (G, 3, 3)
    targets = target_pos.to(points.dtype).view(groups, group_size, 3)
    pivot = targets[:, :1]  # (G, 1, 3)

    def move(x: Tensor) -> Tensor:
        """(G, M, 3) -> rotated about the pivot (R @ offset as an elementwise sum: no TF32 matmul on GPUs)."""
        return (rotation[:, None, :, :] * (x - pivot)[:, :, None, :]).sum(dim=-1) + pivot

    shift = uniform[:, None, :3] * trans_range * (hi - lo)
    moved_targets = move(targets) + shift
    # The smallest correction that brings every target of the group back inside the bounds.
    shift = shift + (lo - moved_targets).clamp(min=0).amax(1, keepdim=True) \
        - (moved_targets - hi).clamp(min=0).amax(1, keepdim=True)
    new_pos = (move(targets) + shift).clamp(lo, hi).view(batch, 3)

    cloud = points.view(groups, group_size * points.shape[1], 3)
    moved = (move(cloud) + shift).view_as(points)
    moved = torch.where(valid.unsqueeze(-1), moved, points)
    new_quat = quat_multiply(yaw_quaternion(yaw.repeat_interleave(group_size)), target_quat.to(points.dtype))
    new_quat = new_quat * torch.where(new_quat[:, :1] < 0, -1.0, 1.0)
    return moved, new_pos, new_quat

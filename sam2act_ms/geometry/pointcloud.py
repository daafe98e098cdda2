"""RGB-D cameras -> one world-frame point cloud, cropped to the scene bounds and normalised into [-1, 1]^3.

Conventions (checked against ManiSkill's own ``obs_mode="pointcloud"``, which agrees to the 1 mm depth quantisation):
- ``depth`` is the OpenCV camera z in int16 millimetres, 0 where the ray hit nothing.
- ``intrinsic_cv`` puts the principal point at ``(W/2, H/2)`` with pixel ``(row, col)`` centred at ``(col + 0.5,
  row + 0.5)``; ignoring the half pixel shifts every point by about 1.8 cm at 1 m with ManiSkill's default cameras.
- ``extrinsic_cv`` maps world to camera: ``p_cam = R @ p_world + t``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import torch
from torch import Tensor

MM_PER_M = 1000.0


@dataclass(frozen=True)
class SceneBounds:
    """Axis-aligned workspace box in world metres (ManiSkill tabletop frame, table top at z = 0).

    A cube is recommended, so one pixel of a virtual view covers the same distance along every axis. The default is
    a 1 m cube (as RVT-2 uses) from just below the table top to 0.98 m above it, x in [-0.45, 0.55] and y in
    [-0.5, 0.5]: it holds every MemoryBench object (x in [-0.25, 0.35]) and the gripper's reach above the table.
    """

    lo: tuple[float, float, float] = (-0.45, -0.50, -0.02)
    hi: tuple[float, float, float] = (0.55, 0.50, 0.98)

    def __post_init__(self) -> None:
        if len(self.lo) != 3 or len(self.hi) != 3:
            raise ValueError(f"SceneBounds lo and hi must have 3 values each, got lo={self.lo}, hi={self.hi}")
        if any(h <= l for l, h in zip(self.lo, self.hi)):
            raise ValueError(f"SceneBounds needs lo < hi on every axis, got lo={self.lo}, hi={self.hi}")

    def tensors(self, like: Tensor) -> tuple[Tensor, Tensor]:
        """``(lo, hi)`` as (3,) tensors with ``like``'s dtype and device."""
        lo = torch.tensor(self.lo, dtype=like.dtype, device=like.device)
        hi = torch.tensor(self.hi, dtype=like.dtype, device=like.device)
        return lo, hi


DEFAULT_BOUNDS = SceneBounds()


def fuse_cameras(obs: Mapping[str, Any], cameras: Sequence[str]) -> tuple[Tensor, Tensor, Tensor]:
    """Unproject several RGB-D cameras of a batched ManiSkill ``rgb+depth`` observation into one point cloud.

    Args:
        obs: needs ``obs["sensor_data"][cam]["rgb"]`` uint8 (B, H, W, 3), ``["depth"]`` int16 mm (B, H, W, 1) and
            ``obs["sensor_param"][cam]["intrinsic_cv"]`` (B, 3, 3), ``["extrinsic_cv"]`` (B, 3, 4) for every camera.
            Tensors or numpy arrays.
        cameras: camera names, in the order their points are concatenated.

    Returns:
        points (B, N, 3) float32 world metres, rgb (B, N, 3) float32 in [0, 1], valid (B, N) bool (False where the
        depth is 0). N = sum of H * W over the cameras, row-major per camera, so clouds of one setup always stack.
    """
    if len(cameras) == 0:
        raise ValueError("fuse_cameras needs at least one camera name")
    sensor_data, sensor_param = obs["sensor_data"], obs["sensor_param"]
    missing = [cam for cam in cameras if cam not in sensor_data or cam not in sensor_param]
    if missing:
        raise KeyError(f"cameras {missing} not in the observation; it has {sorted(sensor_data)}")
    all_points, all_rgb, all_valid = [], [], []
    for cam in cameras:
        depth_mm = torch.as_tensor(sensor_data[cam]["depth"])
        rgb = torch.as_tensor(sensor_data[cam]["rgb"])
        if depth_mm.dim() != 4 or depth_mm.shape[-1] != 1:
            raise ValueError(f"camera {cam!r}: depth must be (B, H, W, 1), got {tuple(depth_mm.shape)}")
        if rgb.shape[:3] != depth_mm.shape[:3] or rgb.shape[-1] != 3:
            raise ValueError(f"camera {cam!r}: rgb {tuple(rgb.shape)} does not match depth {tuple(depth_mm.shape)}")
        device = depth_mm.device
        intrinsic = torch.as_tensor(sensor_param[cam]["intrinsic_cv"], device=device).float()
        extrinsic = torch.as_tensor(sensor_param[cam]["extrinsic_cv"], device=device).float()
        points = unproject_depth(depth_mm[..., 0].float() / MM_PER_M, intrinsic, extrinsic)
        all_points.append(points.flatten(1, 2))
        all_rgb.append((rgb.float() / 255.0).flatten(1, 2))
        all_valid.append((depth_mm[..., 0] > 0).flatten(1, 2))
    return torch.cat(all_points, 1), torch.cat(all_rgb, 1), torch.cat(all_valid, 1)


def unproject_depth(depth: Tensor, intrinsic: Tensor, extrinsic: Tensor) -> Tensor:
    """Depth (B, H, W) metres + intrinsic_cv (B, 3, 3) + extrinsic_cv world->camera (B, 3, 4) -> world (B, H, W, 3)."""
    _, height, width = depth.shape
    rows = torch.arange(height, device=depth.device, dtype=depth.dtype) + 0.5
    cols = torch.arange(width, device=depth.device, dtype=depth.dtype) + 0.5
    fx, fy = intrinsic[:, 0, 0, None, None], intrinsic[:, 1, 1, None, None]
    cx, cy = intrinsic[:, 0, 2, None, None], intrinsic[:, 1, 2, None, None]
    x_cam = (cols[None, None, :] - cx) / fx * depth
    y_cam = (rows[None, :, None] - cy) / fy * depth
    points_cam = torch.stack([x_cam, y_cam, depth], dim=-1)
    rotation, translation = extrinsic[:, :, :3], extrinsic[:, :, 3]
    # p_world = R^T (p_cam - t), as an elementwise sum rather than a matmul, which may run in TF32 on GPUs.
    offset = points_cam - translation[:, None, None, :]
    rows = rotation[:, None, None]  # (B, 1, 1, 3, 3)
    return offset[..., 0:1] * rows[..., 0, :] + offset[..., 1:2] * rows[..., 1, :] + offset[..., 2:3] * rows[..., 2, :]


def crop_to_bounds(points: Tensor, valid: Tensor, bounds: SceneBounds = DEFAULT_BOUNDS) -> Tensor:
    """points (B, N, 3) world metres, valid (B, N) -> valid (B, N), False outside the closed box ``bounds``."""
    lo, hi = bounds.tensors(points)
    inside = ((points >= lo) & (points <= hi)).all(dim=-1)
    return valid & inside


class CubeNormalizer:
    """World metres <-> the [-1, 1]^3 cube: the bounds' centre goes to 0 and each axis is scaled by 2 / extent.

    With cube bounds (the default) the scale is the same on every axis (2 per metre). ``to_world`` is the exact
    algebraic inverse of ``to_cube`` (equal up to float rounding).
    """

    def __init__(self, bounds: SceneBounds = DEFAULT_BOUNDS):
        self.bounds = bounds
        self._center = tuple((l + h) / 2 for l, h in zip(bounds.lo, bounds.hi))
        self._scale = tuple(2.0 / (h - l) for l, h in zip(bounds.lo, bounds.hi))

    def _constants(self, like: Tensor) -> tuple[Tensor, Tensor]:
        center = torch.tensor(self._center, dtype=like.dtype, device=like.device)
        scale = torch.tensor(self._scale, dtype=like.dtype, device=like.device)
        return center, scale

    def to_cube(self, xyz: Tensor) -> Tensor:
        """(..., 3) world metres -> (..., 3) cube coords; the bounds map onto [-1, 1]^3."""
        center, scale = self._constants(xyz)
        return (xyz - center) * scale

    def to_world(self, xyz: Tensor) -> Tensor:
        """(..., 3) cube coords -> (..., 3) world metres."""
        center, scale = self._constants(xyz)
        return xyz / scale + center

    def metres_per_unit(self) -> tuple[float, float, float]:
        """World metres per cube unit along x, y, z (0.5 for a 1 m cube)."""
        return tuple(1.0 / s for s in self._scale)

"""Quaternion (wxyz) <-> extrinsic "xyz" Euler angles <-> discrete bins, batched in torch.

Extrinsic xyz (scipy's lowercase "xyz", as RVT-2): rotate about the fixed x, then y, then z axes, R = Rz(c) Ry(b) Rx(a).
Bins follow RVT-2: angle + 180 degrees divided by the resolution, rounded, 360 wrapped to 0; a bin decodes to
``bin * resolution - 180``. The quaternion is normalised with w >= 0 first (q and -q are the same rotation).
"""
from __future__ import annotations

import math

import torch
from torch import Tensor


def normalize_quaternion(quat: Tensor) -> Tensor:
    """(..., 4) wxyz -> unit quaternion with w >= 0."""
    quat = quat / quat.norm(dim=-1, keepdim=True).clamp(min=1e-12)
    return torch.where(quat[..., :1] < 0, -quat, quat)


def quaternion_to_matrix(quat: Tensor) -> Tensor:
    """(..., 4) wxyz -> (..., 3, 3) rotation matrix."""
    w, x, y, z = normalize_quaternion(quat).unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], dim=-1).view(*quat.shape[:-1], 3, 3)


def quaternion_to_euler_xyz(quat: Tensor) -> Tensor:
    """(..., 4) wxyz -> (..., 3) extrinsic xyz angles in radians, a, c in (-pi, pi], b in [-pi/2, pi/2].

    At gimbal lock (|b| = pi/2) only a - c (or a + c) is defined; a is set to 0 there.
    """
    r = quaternion_to_matrix(quat)
    sin_b = (-r[..., 2, 0]).clamp(-1.0, 1.0)
    b = torch.asin(sin_b)
    locked = sin_b.abs() > 1 - 1e-6
    a = torch.where(locked, torch.zeros_like(b), torch.atan2(r[..., 2, 1], r[..., 2, 2]))
    c = torch.where(locked, torch.atan2(-r[..., 0, 1], r[..., 1, 1]), torch.atan2(r[..., 1, 0], r[..., 0, 0]))
    return torch.stack([a, b, c], dim=-1)


def euler_xyz_to_quaternion(euler: Tensor) -> Tensor:
    """(..., 3) extrinsic xyz angles in radians -> (..., 4) wxyz with w >= 0."""
    half = euler * 0.5
    ca, cb, cc = half.cos().unbind(-1)
    sa, sb, sc = half.sin().unbind(-1)
    # q = qz(c) * qy(b) * qx(a)
    quat = torch.stack([
        cc * cb * ca + sc * sb * sa,
        cc * cb * sa - sc * sb * ca,
        cc * sb * ca + sc * cb * sa,
        sc * cb * ca - cc * sb * sa,
    ], dim=-1)
    return normalize_quaternion(quat)


def quaternion_to_bins(quat: Tensor, num_bins: int) -> Tensor:
    """(..., 4) wxyz -> (..., 3) long bin per Euler axis in [0, num_bins)."""
    resolution = 2 * math.pi / num_bins
    euler = quaternion_to_euler_xyz(quat) + math.pi
    return torch.round(euler / resolution).long() % num_bins


def bins_to_quaternion(bins: Tensor, num_bins: int) -> Tensor:
    """(..., 3) long bins -> (..., 4) wxyz (the bin's angle: bin * resolution - 180 degrees)."""
    resolution = 2 * math.pi / num_bins
    return euler_xyz_to_quaternion(bins.float() * resolution - math.pi)

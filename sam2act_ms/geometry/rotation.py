"""The project's one rotation module: wxyz quaternions, rotation matrices, extrinsic "xyz" Euler angles, yaw about the
world z axis and RVT-2's discrete Euler bins, batched in torch (any leading shape, float32 or float64).

Everything that converts rotations goes through here: the policy's rotation heads and augmentation, the task pack
(scene placement, camera perturbations, demonstrators' planner), the MCAP export. It imports torch only (no
ManiSkill, no model code), so the task pack may use it. Numpy callers wrap: ``f(torch.from_numpy(a)).numpy()``.

Extrinsic xyz (scipy's lowercase "xyz", transforms3d's "sxyz", as RVT-2): rotate about the fixed x, then y, then z
axes, R = Rz(c) Ry(b) Rx(a). Bins follow RVT-2: angle + 180 degrees divided by the resolution, rounded, 360 wrapped
to 0; a bin decodes to ``bin * resolution - 180``. Conversions to Euler angles or bins normalise the quaternion with
w >= 0 first (q and -q are the same rotation).
"""
from __future__ import annotations

import math

import torch
from torch import Tensor


def normalize_quaternion(quat: Tensor) -> Tensor:
    """(..., 4) wxyz -> unit quaternion with w >= 0."""
    quat = quat / quat.norm(dim=-1, keepdim=True).clamp(min=1e-12)
    return torch.where(quat[..., :1] < 0, -quat, quat)


def quat_multiply(q1: Tensor, q2: Tensor) -> Tensor:
    """Hamilton product of wxyz quaternions (..., 4): the rotation ``q2`` followed by ``q1``."""
    w1, x1, y1, z1 = q1.unbind(-1)
    w2, x2, y2, z2 = q2.unbind(-1)
    return torch.stack([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ], dim=-1)


def quaternion_to_matrix(quat: Tensor) -> Tensor:
    """(..., 4) wxyz -> (..., 3, 3) rotation matrix."""
    w, x, y, z = normalize_quaternion(quat).unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], dim=-1).view(*quat.shape[:-1], 3, 3)


def matrix_to_quaternion(matrix: Tensor) -> Tensor:
    """(..., 3, 3) rotation matrix -> (..., 4) wxyz with w >= 0 (Shepperd's method: of the four ways to read the
    quaternion off the matrix, the one through its largest component, well conditioned for every rotation)."""
    m = matrix
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    # row i: 4 q_i (w, x, y, z)
    rows = torch.stack([
        torch.stack([1 + trace, m21 - m12, m02 - m20, m10 - m01], dim=-1),
        torch.stack([m21 - m12, 1 + m00 - m11 - m22, m01 + m10, m02 + m20], dim=-1),
        torch.stack([m02 - m20, m01 + m10, 1 - m00 + m11 - m22, m12 + m21], dim=-1),
        torch.stack([m10 - m01, m02 + m20, m12 + m21, 1 - m00 - m11 + m22], dim=-1),
    ], dim=-2)
    best = torch.stack([trace, m00, m11, m22], dim=-1).argmax(dim=-1)
    quat = rows.gather(-2, best[..., None, None].expand(*best.shape, 1, 4)).squeeze(-2)
    return normalize_quaternion(quat)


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


def yaw_quaternion(yaw: Tensor) -> Tensor:
    """(...) radians -> (..., 4) wxyz rotation about the world z axis, ``(cos(yaw / 2), 0, 0, sin(yaw / 2))`` (not
    sign-normalised: |yaw| > pi gives w < 0)."""
    half = yaw / 2
    zero = torch.zeros_like(half)
    return torch.stack([half.cos(), zero, zero, half.sin()], dim=-1)


def yaw_matrix(yaw: Tensor) -> Tensor:
    """(...) radians -> (..., 3, 3) rotation about the world z axis."""
    cos, sin = yaw.cos(), yaw.sin()
    zero, one = torch.zeros_like(yaw), torch.ones_like(yaw)
    return torch.stack([cos, -sin, zero, sin, cos, zero, zero, zero, one], dim=-1).view(*yaw.shape, 3, 3)


def quaternion_to_bins(quat: Tensor, num_bins: int) -> Tensor:
    """(..., 4) wxyz -> (..., 3) long bin per Euler axis in [0, num_bins)."""
    resolution = 2 * math.pi / num_bins
    euler = quaternion_to_euler_xyz(quat) + math.pi
    return torch.round(euler / resolution).long() % num_bins


def bins_to_quaternion(bins: Tensor, num_bins: int) -> Tensor:
    """(..., 3) long bins -> (..., 4) wxyz (the bin's angle: bin * resolution - 180 degrees)."""
    resolution = 2 * math.pi / num_bins
    return euler_xyz_to_quaternion(bins.float() * resolution - math.pi)


__all__ = ["bins_to_quaternion", "euler_xyz_to_quaternion", "matrix_to_quaternion", "normalize_quaternion",
           "quat_multiply", "quaternion_to_bins", "quaternion_to_euler_xyz", "quaternion_to_matrix", "yaw_matrix",
           "yaw_quaternion"]

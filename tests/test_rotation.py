"""The one rotation module (sam2act_ms.geometry.rotation) against scipy and transforms3d, the libraries it replaced:
quaternion <-> matrix, extrinsic xyz Euler angles, yaw, the Hamilton product and RVT-2's rotation bins."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from sam2act_ms.geometry.rotation import (bins_to_quaternion, euler_xyz_to_quaternion, matrix_to_quaternion,
                                          quat_multiply, quaternion_to_bins, quaternion_to_euler_xyz,
                                          quaternion_to_matrix, yaw_matrix, yaw_quaternion)


def _wxyz(rot: Rotation, dtype=torch.float64) -> torch.Tensor:
    return torch.tensor(rot.as_quat()[:, [3, 0, 1, 2]], dtype=dtype)


def _same_rotation(q1: torch.Tensor, q2: torch.Tensor, atol: float = 1e-9) -> bool:
    """q and -q are the same rotation."""
    return torch.allclose((q1 * q2).sum(-1).abs(), torch.ones(q1.shape[:-1], dtype=q1.dtype), atol=atol)


def test_euler_matches_scipy_extrinsic_xyz():
    rot = Rotation.random(200, random_state=0)
    wxyz = _wxyz(rot)
    ours = quaternion_to_euler_xyz(wxyz)
    expected = torch.tensor(rot.as_euler("xyz"), dtype=torch.float64)
    assert torch.allclose(ours, expected, atol=1e-9)
    assert _same_rotation(euler_xyz_to_quaternion(ours), wxyz)


def test_rotation_bins_round_trip_within_half_a_bin():
    wxyz = _wxyz(Rotation.random(300, random_state=1), torch.float32)
    bins = quaternion_to_bins(wxyz, 72)
    assert bins.dtype == torch.long and bins.min() >= 0 and bins.max() < 72
    decoded = bins_to_quaternion(bins, 72)
    angle = 2 * torch.acos((decoded * wxyz).sum(-1).abs().clamp(max=1.0))
    # each Euler angle is off by at most half a bin (2.5 degrees); rotation angles obey the triangle inequality
    assert angle.max() <= math.radians(3 * 2.5) + 1e-4
    assert torch.equal(quaternion_to_bins(decoded, 72), bins)


def test_matrix_and_quaternion_match_scipy_both_ways():
    # random rotations, and half turns about each axis and a diagonal (trace -1: w = 0, the hard case)
    half_turns = Rotation.from_rotvec(np.pi * np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0] / np.sqrt(2)]))
    rot = Rotation.concatenate([Rotation.random(500, random_state=2), half_turns, Rotation.identity(1)])
    wxyz = _wxyz(rot)
    matrices = torch.tensor(rot.as_matrix())
    assert torch.allclose(quaternion_to_matrix(wxyz), matrices, atol=1e-12)
    ours = matrix_to_quaternion(matrices)
    assert _same_rotation(ours, wxyz, atol=1e-12) and (ours[:, 0] >= 0).all()
    assert torch.allclose(ours.norm(dim=-1), torch.ones(len(ours), dtype=torch.float64), atol=1e-12)
    # batched over any leading shape, float32 too
    assert matrix_to_quaternion(matrices[:6].float().view(2, 3, 3, 3)).shape == (2, 3, 4)


def test_hamilton_product_composes_like_scipy():
    a, b = Rotation.random(100, random_state=3), Rotation.random(100, random_state=4)
    assert _same_rotation(quat_multiply(_wxyz(a), _wxyz(b)), _wxyz(a * b))  # b first, then a


def test_yaw_and_euler_match_transforms3d_exactly():
    """The task pack's former transforms3d calls (axangle2quat about z, euler2quat "sxyz") give the same numbers."""
    from transforms3d.euler import euler2quat
    from transforms3d.quaternions import axangle2quat

    rng = np.random.default_rng(5)
    for yaw in [*rng.uniform(-np.pi, np.pi, 50), 0.0, np.pi / 4, -np.pi / 2]:
        ours = yaw_quaternion(torch.tensor(yaw, dtype=torch.float64)).numpy()
        np.testing.assert_allclose(ours, axangle2quat([0.0, 0.0, 1.0], yaw), rtol=0, atol=1e-15)
        np.testing.assert_allclose(ours, euler2quat(0.0, 0.0, yaw), rtol=0, atol=1e-15)
    for euler in rng.uniform(-0.05, 0.05, (50, 3)):  # camera_pose offsets are within +-0.05 rad
        ours = euler_xyz_to_quaternion(torch.tensor(euler, dtype=torch.float64)).numpy()
        np.testing.assert_allclose(ours, euler2quat(*euler, "sxyz"), rtol=0, atol=1e-15)
    yaw = torch.tensor(rng.uniform(-np.pi, np.pi, 20))
    assert torch.allclose(yaw_matrix(yaw), quaternion_to_matrix(yaw_quaternion(yaw)), atol=1e-12)
    assert yaw_quaternion(torch.zeros(3)).tolist() == [[1.0, 0.0, 0.0, 0.0]] * 3


def test_the_rotation_module_imports_neither_maniskill_nor_the_models():
    code = ("import sys, sam2act_ms.geometry.rotation; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('mani_skill', 'sapien') "
            "or m.startswith('sam2act_ms.models')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("folder", ["tasks", "eval", "trainer", "sam2act_ms", "benchmarks", "scripts"])
def test_no_other_rotation_library_is_used(folder):
    """scipy's Rotation and transforms3d stay test oracles; the code converts rotations through the one module."""
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    module = repo / "sam2act_ms" / "geometry" / "rotation.py"  # names the libraries it matches
    others = ("transforms3d", "scipy.spatial.transform", "rotation_conversions", "sam2act_ms.models.rotation")
    offenders = [str(p) for p in (repo / folder).rglob("*.py")
                 if p != module and any(s in p.read_text() for s in others)]
    assert offenders == []

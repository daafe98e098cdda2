"""Analytic ray-cast tabletop scenes in ManiSkill's ``rgb+depth`` observation format (for tests and the benchmark).

The scene is the table top (z = 0, a 1.2 m square), a sphere and an axis-aligned box; cameras are pinhole cameras
with ManiSkill's conventions (OpenCV extrinsics world->camera, principal point at the image centre, pixel centres at
+0.5, z-depth in int16 millimetres, 0 = no hit).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

# Five cameras placed like the MemoryBench ones: (eye, look-at target), world metres.
TABLETOP_CAMERAS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "front": ((0.9, 0.0, 0.55), (0.05, 0.0, 0.1)),
    "left_shoulder": ((-0.35, 0.55, 0.75), (0.15, -0.05, 0.05)),
    "right_shoulder": ((-0.35, -0.55, 0.75), (0.15, 0.05, 0.05)),
    "overhead": ((0.1, 0.0, 1.1), (0.12, 0.0, 0.0)),
    "wrist": ((0.1, 0.05, 0.45), (0.12, 0.05, 0.0)),
}
TABLE_HALF_SIZE = 0.6


@dataclass(frozen=True)
class TabletopScene:
    sphere_center: tuple[float, float, float] = (0.15, -0.15, 0.06)
    sphere_radius: float = 0.06
    box_lo: tuple[float, float, float] = (0.0, 0.1, 0.0)
    box_hi: tuple[float, float, float] = (0.1, 0.2, 0.1)
    table_rgb: tuple[int, int, int] = (150, 120, 90)
    sphere_rgb: tuple[int, int, int] = (220, 40, 40)
    box_rgb: tuple[int, int, int] = (40, 60, 220)


def look_at_extrinsic(eye: Tensor, target: Tensor) -> Tensor:
    """(3,), (3,) -> (3, 4) OpenCV world->camera extrinsic for a camera at ``eye`` looking at ``target``, z up."""
    forward = target - eye
    forward = forward / forward.norm()
    up = torch.tensor([0.0, 0.0, 1.0], dtype=eye.dtype)
    if torch.cross(forward, up, dim=0).norm() < 1e-6:  # looking straight down: let image-up be +x
        up = torch.tensor([1.0, 0.0, 0.0], dtype=eye.dtype)
    right = torch.cross(forward, up, dim=0)
    right = right / right.norm()
    down = torch.cross(forward, right, dim=0)
    rotation = torch.stack([right, down, forward])
    return torch.cat([rotation, (-rotation @ eye)[:, None]], dim=1)


def pinhole_intrinsic(size: int, fov_deg: float) -> Tensor:
    focal = (size / 2) / math.tan(math.radians(fov_deg) / 2)
    return torch.tensor([[focal, 0.0, size / 2], [0.0, focal, size / 2], [0.0, 0.0, 1.0]])


def _ray_hits(origin: Tensor, dirs: Tensor, scene: TabletopScene) -> tuple[Tensor, Tensor]:
    """origin (3,), dirs (M, 3) with camera-z component 1 -> hit distance along dirs (M,) (inf = none), object id."""
    inf = torch.full(dirs.shape[:1], math.inf, dtype=dirs.dtype)
    hits = []
    # table top
    t = -origin[2] / dirs[:, 2]
    at = origin + t[:, None] * dirs
    on_table = (t > 0) & (at[:, 0].abs() <= TABLE_HALF_SIZE) & (at[:, 1].abs() <= TABLE_HALF_SIZE)
    hits.append(torch.where(on_table, t, inf))
    # sphere: |o + t d - c|^2 = r^2
    oc = origin - torch.tensor(scene.sphere_center, dtype=dirs.dtype)
    a = (dirs * dirs).sum(-1)
    b = 2 * (dirs * oc).sum(-1)
    c = (oc * oc).sum() - scene.sphere_radius ** 2
    disc = b * b - 4 * a * c
    t = (-b - disc.clamp(min=0).sqrt()) / (2 * a)
    hits.append(torch.where((disc >= 0) & (t > 0), t, inf))
    # box: slab test
    lo = (torch.tensor(scene.box_lo, dtype=dirs.dtype) - origin) / dirs
    hi = (torch.tensor(scene.box_hi, dtype=dirs.dtype) - origin) / dirs
    t_near = torch.minimum(lo, hi).amax(-1)
    t_far = torch.maximum(lo, hi).amin(-1)
    hits.append(torch.where((t_near <= t_far) & (t_near > 0), t_near, inf))
    distance, object_id = torch.stack(hits, -1).min(-1)
    return distance, object_id


def tabletop_observation(batch: int = 1, size: int = 128, cameras: tuple[str, ...] = tuple(TABLETOP_CAMERAS),
                         scene: TabletopScene = TabletopScene(), fov_deg: float = 70.0) -> dict:
    """A batched ManiSkill-style observation dict of ``scene`` seen by ``cameras`` (same scene in every sample)."""
    sensor_data, sensor_param = {}, {}
    intrinsic = pinhole_intrinsic(size, fov_deg).double()
    colours = torch.tensor([scene.table_rgb, scene.sphere_rgb, scene.box_rgb], dtype=torch.uint8)
    rows, cols = torch.meshgrid(torch.arange(size, dtype=torch.float64) + 0.5,
                                torch.arange(size, dtype=torch.float64) + 0.5, indexing="ij")
    dirs_cam = torch.stack([(cols - intrinsic[0, 2]) / intrinsic[0, 0], (rows - intrinsic[1, 2]) / intrinsic[1, 1],
                            torch.ones_like(rows)], dim=-1).view(-1, 3)
    for cam in cameras:
        eye, target = (torch.tensor(v, dtype=torch.float64) for v in TABLETOP_CAMERAS[cam])
        extrinsic = look_at_extrinsic(eye, target)
        # camera-z of the hit equals the ray parameter because dirs_cam has z = 1
        distance, object_id = _ray_hits(eye, dirs_cam @ extrinsic[:, :3], scene)
        depth_mm = torch.where(distance.isfinite(), (distance * 1000).round(), torch.zeros_like(distance))
        depth_mm = depth_mm.clamp(max=32767).to(torch.int16).view(size, size, 1)
        rgb = torch.where(distance.isfinite()[:, None], colours[object_id], torch.zeros(3, dtype=torch.uint8))
        sensor_data[cam] = {"rgb": rgb.view(size, size, 3).expand(batch, -1, -1, -1).clone(),
                            "depth": depth_mm.expand(batch, -1, -1, -1).clone()}
        sensor_param[cam] = {"intrinsic_cv": intrinsic.float().expand(batch, -1, -1).clone(),
                             "extrinsic_cv": extrinsic.float().expand(batch, -1, -1).clone()}
    return {"sensor_data": sensor_data, "sensor_param": sensor_param}

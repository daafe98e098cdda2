"""The three orthographic virtual views on the faces of the [-1, 1]^3 cube, and the maps between cube and pixels.

Every view is a right-handed OpenCV-style camera (x right, y down, z forward) outside a + face of the cube, looking
inwards, so no image is mirrored. In world terms (ManiSkill tabletop frame: robot at -x facing +x, table top z = 0):

======  =========== ==================  ============  ============
view    looks along camera sits at      column grows  row grows
======  =========== ==================  ============  ============
top     -z          above the table     toward -y     toward -x (robot at the bottom of the image)
front   -x          in front, facing    toward +y     toward -z (table at the bottom)
                    the robot
side    -y          on the +y side      toward -x     toward -z (table at the bottom)
======  =========== ==================  ============  ============

Pixels: an image of S pixels spans the 2 cube units, pixel ``i`` covers ``[-1 + 2i/S, -1 + 2(i+1)/S)`` of its axis and
its centre sits at the integer pixel coordinate ``i`` (so coordinate ``u = (a + 1) * S / 2 - 0.5`` for the signed
axis value ``a``, and a point falls into pixel ``floor(u + 0.5)``).

Depth: ``(1 - a_view) / 2`` where ``a_view`` is the coordinate along the axis the view looks down (z, x, y): 0 on the
face nearest the camera, 1 on the far face. Smaller depth is nearer and wins the z-buffer.
"""
from __future__ import annotations

import torch
from torch import Tensor

VIEWS: tuple[str, ...] = ("top", "front", "side")
NUM_VIEWS = len(VIEWS)

# Per view: (column axis, column sign, row axis, row sign, depth axis), following the table in the module docstring.
_VIEW_AXES: tuple[tuple[int, float, int, float, int], ...] = (
    (1, -1.0, 0, -1.0, 2),  # top
    (1, +1.0, 2, -1.0, 0),  # front
    (0, -1.0, 2, -1.0, 1),  # side
)
COL_AXES = tuple(a[0] for a in _VIEW_AXES)
COL_SIGNS = tuple(a[1] for a in _VIEW_AXES)
ROW_AXES = tuple(a[2] for a in _VIEW_AXES)
ROW_SIGNS = tuple(a[3] for a in _VIEW_AXES)
DEPTH_AXES = tuple(a[4] for a in _VIEW_AXES)


def check_img_size(img_size: int) -> None:
    """Raise a ValueError unless ``img_size`` is a positive int."""
    if not isinstance(img_size, int) or img_size < 1:
        raise ValueError(f"img_size must be a positive int, got {img_size!r}")


def view_coordinates(points: Tensor) -> Tensor:
    """points (..., 3) cube -> (..., V, 3): per view the signed column-axis value, the signed row-axis value (both in
    [-1, 1] inside the cube, growing right and down) and the depth ``(1 - a_view) / 2``, computed as
    ``-0.5 * a_view + 0.5``.

    Elementwise on purpose (a matmul may run in TF32 on GPUs): sign flips and halving are exact, so every user of
    these numbers (renderer, heatmaps, tests) agrees to the bit."""
    col = points[..., list(COL_AXES)] * torch.tensor(COL_SIGNS, dtype=points.dtype, device=points.device)
    row = points[..., list(ROW_AXES)] * torch.tensor(ROW_SIGNS, dtype=points.dtype, device=points.device)
    depth = points[..., list(DEPTH_AXES)].mul(-0.5).add_(0.5)
    return torch.stack([col, row, depth], dim=-1)


def view_depths(points: Tensor) -> Tensor:
    """points (..., 3) cube -> depth (..., V) in each view, 0 at the face nearest the view's camera, 1 at the far face."""
    return view_coordinates(points)[..., 2]


def project_to_views(points: Tensor, img_size: int) -> Tensor:
    """points (B, P, 3) cube coords -> pixel coords (B, P, V, 2) as continuous (col, row) = (u, v).

    Pixel centres are at integer coordinates (see the module docstring); nothing is clamped, so points outside the
    cube land outside ``[-0.5, img_size - 0.5]``.
    """
    check_img_size(img_size)
    if points.shape[-1] != 3:
        raise ValueError(f"points must end in 3 coordinates, got shape {tuple(points.shape)}")
    return view_coordinates(points)[..., :2].add(1.0).mul_(img_size / 2.0).sub_(0.5)


def unproject_from_views(uv: Tensor, depth: Tensor, img_size: int) -> Tensor:
    """Inverse of ``project_to_views`` + ``view_depths``: uv (..., V, 2), depth (..., V) -> cube points (..., V, 3).

    View ``v``'s pixel coordinate and depth give one full 3D point, so the result holds one estimate per view.
    """
    check_img_size(img_size)
    if uv.shape[-2:] != (NUM_VIEWS, 2) or depth.shape[-1] != NUM_VIEWS:
        raise ValueError(f"uv must be (..., {NUM_VIEWS}, 2) and depth (..., {NUM_VIEWS}), "
                         f"got {tuple(uv.shape)} and {tuple(depth.shape)}")
    signed = (uv + 0.5) * (2.0 / img_size) - 1.0
    points = uv.new_zeros(*depth.shape, 3)
    for v in range(NUM_VIEWS):
        points[..., v, COL_AXES[v]] = signed[..., v, 0] * COL_SIGNS[v]
        points[..., v, ROW_AXES[v]] = signed[..., v, 1] * ROW_SIGNS[v]
        points[..., v, DEPTH_AXES[v]] = 1.0 - 2.0 * depth[..., v]
    return points


def pixel_indices(points: Tensor, img_size: int) -> tuple[Tensor, Tensor]:
    """points (..., 3) cube -> integer (col, row) (..., V) of the pixel each point falls in, clamped to the image.

    Clamping only matters on the closed boundary: a = +1 would be pixel ``img_size`` and is put into the last one.
    """
    index = pixel_grid_index(view_coordinates(points)[..., :2], img_size).long()
    return index[..., 0], index[..., 1]


def pixel_grid_index(signed: Tensor, img_size: int) -> Tensor:
    """Signed axis values (...) -> pixel index (...) as whole floats, ``floor((a + 1) * S / 2)`` clamped to [0, S-1]."""
    return signed.add(1.0).mul_(img_size / 2.0).floor_().clamp_(0, img_size - 1)

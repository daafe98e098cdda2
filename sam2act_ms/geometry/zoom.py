"""Coarse-to-fine zoom: re-centre the cube on a point and magnify, so the fine views cover 2 / scale cube units
(25 cm of a 1 m workspace at the default x4, about 1.1 mm per pixel at 224 px). Points that leave [-1, 1]^3 after
zooming are simply not drawn by the renderer."""
from __future__ import annotations

from torch import Tensor

DEFAULT_ZOOM = 4.0


def _center_like(points: Tensor, center: Tensor, scale: float) -> Tensor:
    if not scale > 0:
        raise ValueError(f"zoom scale must be > 0, got {scale}")
    if points.shape[-1] != 3 or center.shape != (points.shape[0], 3):
        raise ValueError(f"need points (B, ..., 3) and center (B, 3), got {tuple(points.shape)} and "
                         f"{tuple(center.shape)}")
    return center.to(points.dtype).view(center.shape[0], *([1] * (points.dim() - 2)), 3)


def zoom_in(points: Tensor, center: Tensor, scale: float = DEFAULT_ZOOM) -> Tensor:
    """points (B, N, 3) or (B, 3) cube coords, center (B, 3) cube coords -> zoomed cube coords, same shape."""
    return (points - _center_like(points, center, scale)) * scale


def zoom_out(points: Tensor, center: Tensor, scale: float = DEFAULT_ZOOM) -> Tensor:
    """Exact inverse of ``zoom_in`` with the same center and scale (maps fine-stage predictions back)."""
    return points / scale + _center_like(points, center, scale)

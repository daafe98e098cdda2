"""The straightforward renderer the fast one (``OrthoRenderer``) is checked against, in the renderer benchmark and
the geometry tests: a z-buffer scatter per sample and view, then a second scatter that picks the nearest point's
index."""
from __future__ import annotations

import torch
from torch import Tensor

from sam2act_ms.geometry.renderer import BACKGROUND_DEPTH, NUM_RENDER_CHANNELS, pixel_location_channels
from sam2act_ms.geometry.views import NUM_VIEWS, pixel_indices, view_depths


def splat_offsets(radius: int) -> list[tuple[int, int]]:
    """Pixel offsets (d_row, d_col) of a disk of ``radius`` pixels."""
    return [(dr, dc) for dr in range(-radius, radius + 1) for dc in range(-radius, radius + 1)
            if dr * dr + dc * dc <= radius * radius]


def reference_render(points: Tensor, rgb: Tensor, valid: Tensor | None, img_size: int,
                     splat_radius: int = 0) -> Tensor:
    """Per-sample, per-view z-buffer that splats each point onto its disk of pixels; same output and tie rule
    (nearest, then lowest point index) as OrthoRenderer. ``points`` (B, N, 3) in the unit cube, ``rgb`` (B, N, 3),
    ``valid`` (B, N) or None -> (B, NUM_VIEWS, NUM_RENDER_CHANNELS, img_size, img_size)."""
    batch, num_points, _ = points.shape
    points = points.float()
    size = img_size
    images = torch.zeros(batch, NUM_VIEWS, NUM_RENDER_CHANNELS, size, size, device=points.device)
    images[:, :, 6] = BACKGROUND_DEPTH
    images[:, :, 7:] = pixel_location_channels(size, points.device)
    for b in range(batch):
        keep = (points[b].abs() <= 1.0).all(-1)
        if valid is not None:
            keep &= valid[b]
        index = keep.nonzero()[:, 0]
        pts, feats = points[b, index], torch.cat([points[b, index], rgb[b, index].float()], -1)
        col, row = pixel_indices(pts, size)
        depth = view_depths(pts)
        for v in range(NUM_VIEWS):
            pix, dep, idx = [], [], []
            for d_row, d_col in splat_offsets(splat_radius):
                r, c = row[:, v] + d_row, col[:, v] + d_col
                inside = (r >= 0) & (r < size) & (c >= 0) & (c < size)
                pix.append((r * size + c)[inside])
                dep.append(depth[inside, v])
                idx.append(torch.arange(len(pts), device=pts.device)[inside])
            pix, dep, idx = torch.cat(pix), torch.cat(dep), torch.cat(idx)
            zbuffer = torch.full((size * size,), float("inf"), device=pts.device)
            zbuffer.scatter_reduce_(0, pix, dep, reduce="amin")
            front = dep == zbuffer[pix]
            winner = torch.full((size * size,), len(pts), dtype=torch.long, device=pts.device)
            winner.scatter_reduce_(0, pix[front], idx[front], reduce="amin")
            hit = winner < len(pts)
            image = images[b, v].view(NUM_RENDER_CHANNELS, size * size)
            image[:6, hit] = feats[winner[hit]].T
            image[6, hit] = view_depths(feats[winner[hit], :3])[:, v]
    return images

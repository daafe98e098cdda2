"""Orthographic z-buffered point renderer for the three virtual views, in plain PyTorch (CPU and CUDA alike).

All B * V images are z-buffered by one fused ``scatter_reduce(amin)`` over a flat buffer of V * B * H * W pixels.
The reduced value packs the point's depth and its index into one int64 key, ``depth_bits << 32 | point_index``:
non-negative float32 bit patterns sort like the floats, so the minimum key is the nearest point, and equal depths go
to the lowest point index. The result is deterministic and independent of thread or atomic order. Splatting is a
min filter over the key buffer (``disk_min_filter``), so its cost does not grow with the number of points. The
features are then gathered per image straight into the output.

Output channels (``NUM_RENDER_CHANNELS = 10``), per view, as RVT-2 orders them:

==========  =========================================================  ==========
channels    content                                                    background
==========  =========================================================  ==========
0:3         xyz of the winning point in the input (cube) coordinates   0
3:6         rgb of the winning point, [0, 1]                           0
6           depth, 0 at the cube face nearest the camera, 1 far face   -1
7           view index, -1 (top), 0 (front), 1 (side)                  (always)
8, 9        pixel centre row, column as signed axis values in (-1, 1)  (always)
==========  =========================================================  ==========

Unlike RVT-2 the depth is absolute rather than mean-centred over the image, so a rendered pixel unprojects exactly
(``views.unproject_from_views``). See ``views`` for the axis and pixel conventions.
"""
from __future__ import annotations

import math
import sys

import torch
from torch import Tensor

from .views import COL_AXES, COL_SIGNS, DEPTH_AXES, NUM_VIEWS, ROW_AXES, ROW_SIGNS, VIEWS, pixel_grid_index

if sys.byteorder != "little":  # the int64 keys are assembled from two int32 words
    raise ImportError("sam2act_ms.geometry.renderer needs a little-endian machine")

__all__ = ["VIEWS", "NUM_RENDER_CHANNELS", "BACKGROUND_DEPTH", "OrthoRenderer", "disk_min_filter",
           "pixel_location_channels"]

NUM_RENDER_CHANNELS = 10
BACKGROUND_DEPTH = -1.0


def pixel_location_channels(img_size: int, device=None) -> Tensor:
    """The constant channels 7:10: (V, 3, H, W) view index, pixel-centre row and column, each in [-1, 1]."""
    centres = (torch.arange(img_size, dtype=torch.float32, device=device) + 0.5) * (2.0 / img_size) - 1.0
    view_index = torch.linspace(-1.0, 1.0, NUM_VIEWS, device=device)
    loc = torch.empty(NUM_VIEWS, 3, img_size, img_size, device=device)
    loc[:, 0] = view_index[:, None, None]
    loc[:, 1] = centres[None, :, None]
    loc[:, 2] = centres[None, None, :]
    return loc


class OrthoRenderer:
    """Renders (B, N) points in the [-1, 1]^3 cube into the top, front and side views.

    Points outside the closed cube, or with ``valid`` False, are not drawn. With ``splat_radius`` r > 0 every point
    also covers the pixels of a disk of radius r (``dr^2 + dc^2 <= r^2``) around its own, with its own depth and
    features, and the z-buffer keeps the nearest point per pixel: the splat fills holes between sparse points
    without blurring depth edges.

    Measured on ReopenDrawer-v1 (five 128^2 cameras): at 224 px the coarse top view has 47 % empty pixels with
    radius 0 and 11 % with radius 1; the x4 fine views (1.1 mm per pixel) need radius 3 or more to look solid.
    """

    def __init__(self, img_size: int, splat_radius: int = 0, device=None):
        if not isinstance(img_size, int) or img_size < 1:
            raise ValueError(f"img_size must be a positive int, got {img_size!r}")
        if not isinstance(splat_radius, int) or splat_radius < 0:
            raise ValueError(f"splat_radius must be an int >= 0 (pixels), got {splat_radius!r}")
        self.img_size = img_size
        self.splat_radius = splat_radius
        self._pixel_loc = pixel_location_channels(img_size, device)

    def render(self, points: Tensor, rgb: Tensor, valid: Tensor | None = None) -> Tensor:
        """points (B, N, 3) cube coords, rgb (B, N, 3), valid (B, N) bool or None -> (B, V=3, 10, H, W) float32."""
        if points.dim() != 3 or points.shape[-1] != 3:
            raise ValueError(f"points must be (B, N, 3), got {tuple(points.shape)}")
        if rgb.shape != points.shape:
            raise ValueError(f"rgb must be (B, N, 3) like points {tuple(points.shape)}, got {tuple(rgb.shape)}")
        if valid is not None and valid.shape != points.shape[:2]:
            raise ValueError(f"valid must be (B, N) = {tuple(points.shape[:2])}, got {tuple(valid.shape)}")
        batch, num_points, _ = points.shape
        if batch * num_points >= 2**31:
            raise ValueError(f"at most 2**31 - 1 points per batch, got {batch} x {num_points}")
        size = self.img_size
        device = points.device
        flat_points = points.reshape(batch * num_points, 3).float()
        keep = flat_points.abs().amax(dim=-1) <= 1.0
        if valid is not None:
            keep &= valid.reshape(-1).to(device)
        kept = keep.nonzero()[:, 0]  # b * N + n, increasing, so compact indices keep each sample's point order
        num_kept = kept.shape[0]

        # Channel-major table of the kept points plus one background column (index M):
        # rows x, y, z, r, g, b, then the depth in each view (the z-buffer's own values, so channel 6 matches it).
        table = flat_points.new_empty(6 + NUM_VIEWS, num_kept + 1)
        table[0:3, :num_kept] = flat_points.index_select(0, kept).T
        table[3:6, :num_kept] = rgb.reshape(batch * num_points, 3).to(table).index_select(0, kept).T
        for v in range(NUM_VIEWS):  # (1 - a) / 2 as -0.5 a + 0.5, the rounding of views.view_coordinates
            torch.add(table[DEPTH_AXES[v], :num_kept].mul(-0.5), 0.5, out=table[6 + v, :num_kept])
        table[0:6, num_kept] = 0.0
        table[6:, num_kept] = BACKGROUND_DEPTH
        sample = torch.div(kept, num_points, rounding_mode="floor")
        winner = self._zbuffer(table[:, :num_kept], sample, batch)  # (V, B, H*W) int32

        images = torch.empty(batch, NUM_VIEWS, NUM_RENDER_CHANNELS, size, size, device=device)
        for b in range(batch):
            for v in range(NUM_VIEWS):
                torch.index_select(table[0:6], 1, winner[v, b], out=images[b, v, 0:6].view(6, size * size))
                torch.index_select(table[6 + v], 0, winner[v, b], out=images[b, v, 6].view(size * size))
        images[:, :, 7:] = self._pixel_loc.to(device)
        return images

    def _zbuffer(self, table: Tensor, sample: Tensor, batch: int) -> Tensor:
        """Kept-point table rows (x, y, z, r, g, b, depth per view) (6 + V, M) and each point's sample (M,) ->
        (V, B, H*W) int32 index of each pixel's winning point: the nearest, ties to the lowest index; M if none."""
        size = self.img_size
        device = table.device
        num_kept = table.shape[1]
        pixel_along: dict[tuple[int, float], Tensor] = {}  # (axis, sign) -> (M,) pixel index, 4 distinct of 6
        for axis, sign in zip(ROW_AXES + COL_AXES, ROW_SIGNS + COL_SIGNS):
            if (axis, sign) not in pixel_along:
                pixel_along[axis, sign] = pixel_grid_index(table[axis] * sign, size)
        rows = torch.stack([pixel_along[ROW_AXES[v], ROW_SIGNS[v]] for v in range(NUM_VIEWS)])  # (V, M) floats
        cols = torch.stack([pixel_along[COL_AXES[v], COL_SIGNS[v]] for v in range(NUM_VIEWS)])
        image_pixels = batch * size * size
        # Buffer layout (V, B, H*W).
        flat = torch.add(cols, rows, alpha=size).long()
        flat += sample * (size * size)
        flat += torch.arange(NUM_VIEWS, device=device).unsqueeze(-1) * image_pixels
        # Key = depth bits (high word) | point index (low word), two int32 words read as one little-endian int64.
        # The bits of a non-negative float32 are ordered like the float; depth is >= +0.0 inside the cube.
        key = torch.empty(NUM_VIEWS, num_kept, 2, dtype=torch.int32, device=device)
        key[..., 0] = torch.arange(num_kept, dtype=torch.int32, device=device)
        key[..., 1] = table[6:6 + NUM_VIEWS].view(torch.int32)
        # Empty pixels keep a key above every real one whose index word decodes to M (the background column).
        empty = ((2**31 - 1) << 32) | num_kept
        buffer = torch.full((NUM_VIEWS * image_pixels,), empty, dtype=torch.int64, device=device)
        buffer.scatter_reduce_(0, flat.view(-1), key.view(torch.int64).view(-1), reduce="amin")
        buffer = disk_min_filter(buffer.view(NUM_VIEWS * batch, size, size), self.splat_radius, empty)
        low_words = buffer.view(torch.int32)[..., 0::2]
        return low_words.contiguous().view(NUM_VIEWS, batch, size * size)


def disk_min_filter(keys: Tensor, radius: int, fill: int) -> Tensor:
    """keys (I, H, W) -> (I, H, W), each pixel the minimum over the disk of ``radius`` pixels around it, with
    ``fill`` beyond the image border.

    Splatting every point onto a disk and z-buffering equals z-buffering first and then taking this minimum (min is
    associative and the disk symmetric), so the splat costs O(pixels * radius) instead of O(points * radius^2):
    row minima over growing half-widths, then for each row offset the row minimum of that offset's half-width."""
    if radius == 0:
        return keys
    images, height, width = keys.shape
    padded = keys.new_full((images, height + 2 * radius, width + 2 * radius), fill)
    padded[:, radius:radius + height, radius:radius + width] = keys
    row_min = [padded[:, :, radius:radius + width]]
    for half_width in range(1, radius + 1):
        left = padded[:, :, radius - half_width:radius - half_width + width]
        right = padded[:, :, radius + half_width:radius + half_width + width]
        row_min.append(torch.minimum(row_min[-1], torch.minimum(left, right)))
    out = row_min[radius][:, radius:radius + height]
    for d_row in range(1, radius + 1):
        half_width = math.isqrt(radius * radius - d_row * d_row)
        out = torch.minimum(out, row_min[half_width][:, radius - d_row:radius - d_row + height])
        out = torch.minimum(out, row_min[half_width][:, radius + d_row:radius + d_row + height])
    return out

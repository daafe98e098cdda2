"""Heatmaps <-> 3D points: Gaussian targets per view, and the 3D point that best explains V predicted heatmaps.

``HeatmapTo3D`` scores a G^3 grid of cube cell centres the way RVT-2 does: softmax each view's logits over its pixels,
sample each view at the grid points' projections (bilinear), average over the views and take the argmax. A grid
point's projection into a view depends only on its two in-plane coordinates, so each view is sampled once on a G x G
grid and a grid point's score is ``top[x, y] + front[y, z] + side[x, z]``. The argmax over the G^3 volume is then
found exactly by a bound that skips the (x, y) columns that cannot hold it, so the full-resolution grid (G = image
size, one cell per pixel, the RVT-2 choice and our default) costs about 2 ms per sample at 224 px for a peaked
heatmap, and at worst (a flat heatmap) the plain G^3 sweep. Nothing of size G^3 is cached or stored.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor

from .views import COL_AXES, COL_SIGNS, NUM_VIEWS, ROW_AXES, ROW_SIGNS, check_img_size, project_to_views

__all__ = ["project_to_views", "gaussian_heatmaps", "HeatmapTo3D", "grid_cell_centres"]

# Score elements per chunk of the argmax search: bounds memory and stays cache-sized.
_CHUNK_ELEMENTS = 1 << 18


def gaussian_heatmaps(points: Tensor, img_size: int, sigma: float = 1.5) -> Tensor:
    """points (B, 3) cube coords -> target heatmaps (B, V, H, W), each view summing to 1.

    Each view holds ``exp(-d^2 / (2 sigma^2))`` of the pixel-centre distance ``d`` (pixels) to the point's continuous
    projection, set to 0 where ``d > 3 sigma`` (RVT-2's cut below the 3-sigma value), then normalised.
    """
    check_img_size(img_size)
    if points.dim() != 2 or points.shape[-1] != 3:
        raise ValueError(f"points must be (B, 3), got {tuple(points.shape)}")
    if not sigma > 0:
        raise ValueError(f"sigma must be > 0 pixels, got {sigma}")
    uv = project_to_views(points[:, None].float(), img_size)[:, 0]  # (B, V, 2)
    pixel = torch.arange(img_size, dtype=torch.float32, device=points.device)
    d2_col = (pixel.view(1, 1, 1, -1) - uv[..., 0, None, None]) ** 2
    d2_row = (pixel.view(1, 1, -1, 1) - uv[..., 1, None, None]) ** 2
    d2 = d2_col + d2_row
    heatmaps = torch.exp(-d2 / (2.0 * sigma * sigma)) * (d2 <= (3.0 * sigma) ** 2)
    total = heatmaps.sum(dim=(-2, -1), keepdim=True)
    if (total == 0).any():
        bad = points[(total == 0).flatten(1).any(dim=1)]
        raise ValueError(f"points {bad.tolist()} project more than 3 sigma outside a {img_size}px view; "
                         f"targets must lie in (or within 3 sigma of) the [-1, 1]^3 cube")
    return heatmaps / total


def grid_cell_centres(grid_size: int, device=None) -> Tensor:
    """(G,) centres of G equal cells spanning [-1, 1]: ``-1 + (2 i + 1) / G``."""
    return (torch.arange(grid_size, dtype=torch.float32, device=device) * 2.0 + 1.0) / grid_size - 1.0


class HeatmapTo3D:
    """(B, V, H, W) heatmap logits -> (B, 3) cube point: the best of a G^3 grid of cell centres (only the G x G
    sampling grid of each view is cached).

    ``grid_size`` G defaults to the image size, so a grid cell is one pixel wide and sampling hits pixel centres.
    A smaller G is coarser (cell 2 / G cube units) and proportionally cheaper. Ties go to the lowest (x, y, z) index.
    """

    def __init__(self, img_size: int, grid_size: int | None = None, device=None):
        check_img_size(img_size)
        grid_size = img_size if grid_size is None else grid_size
        if not isinstance(grid_size, int) or grid_size < 2:
            raise ValueError(f"grid_size must be an int >= 2, got {grid_size!r}")
        self.img_size = img_size
        self.grid_size = grid_size
        self.centres = grid_cell_centres(grid_size, device)
        self._sample_grids = self._build_sample_grids(self.centres)

    @staticmethod
    def _build_sample_grids(centres: Tensor) -> Tensor:
        """(V, G, G, 2) grid_sample coordinates; view v's entry [p, q] is the grid point with index p along its
        column axis and q along its row axis. With ``align_corners=False`` the normalised coordinate of a
        projection is exactly the signed cube coordinate on that image axis."""
        grids = []
        for v in range(NUM_VIEWS):
            col = centres.view(-1, 1).expand(-1, len(centres)) * COL_SIGNS[v]
            row = centres.view(1, -1).expand(len(centres), -1) * ROW_SIGNS[v]
            grids.append(torch.stack([col, row], dim=-1))
        return torch.stack(grids)

    def view_scores(self, heatmap_logits: Tensor) -> list[Tensor]:
        """(B, V, H, W) logits -> per view the softmaxed heatmap sampled on the grid, (B, G, G) indexed by the two
        in-plane cube axes in increasing axis order: top (x, y), front (y, z), side (x, z)."""
        if heatmap_logits.dim() != 4 or heatmap_logits.shape[1] != NUM_VIEWS:
            raise ValueError(f"heatmap_logits must be (B, {NUM_VIEWS}, H, W), got {tuple(heatmap_logits.shape)}")
        if heatmap_logits.shape[-2:] != (self.img_size, self.img_size):
            raise ValueError(f"heatmaps must be {self.img_size}x{self.img_size}, got {tuple(heatmap_logits.shape[-2:])}")
        batch = heatmap_logits.shape[0]
        probs = heatmap_logits.float().flatten(2).softmax(dim=-1).view_as(heatmap_logits)
        grids = self._sample_grids.to(probs.device)
        maps = []
        for v in range(NUM_VIEWS):
            grid = grids[v].unsqueeze(0).expand(batch, -1, -1, -1)
            sampled = F.grid_sample(probs[:, v:v + 1], grid, mode="bilinear", padding_mode="border",
                                    align_corners=False)[:, 0]  # (B, G, G) indexed [col-axis, row-axis]
            maps.append(sampled if COL_AXES[v] < ROW_AXES[v] else sampled.transpose(1, 2))
        return maps

    def __call__(self, heatmap_logits: Tensor) -> Tensor:
        """(B, V, H, W) logits -> (B, 3) cube coords of the best-scoring grid point (softmax per view, view mean)."""
        top, front, side = (m / NUM_VIEWS for m in self.view_scores(heatmap_logits))
        centres = self.centres.to(top.device)
        best = torch.stack([self._argmax(top[b], front[b], side[b]) for b in range(top.shape[0])])
        return centres[best]

    def _argmax(self, top: Tensor, front: Tensor, side: Tensor) -> Tensor:
        """Exact argmax (ix, iy, iz) of ``top[x, y] + front[y, z] + side[x, z]`` over the G^3 grid, ties to the
        lowest flat index, by bounding: a column (x, y) can only hold the maximum if its bound
        ``top[x, y] + max_z front[y, z] + max_z side[x, z]`` reaches the exact best of the most promising column,
        so only those columns are scored. For peaked heatmaps that is a handful of columns instead of G^2; in the
        worst case (flat heatmaps) it is all of them. Sums use one operation order everywhere, and float rounding
        is monotone, so the bound holds exactly."""
        size = self.grid_size
        bound = top + front.amax(dim=1)[None, :] + side.amax(dim=1)[:, None]
        seed = bound.flatten().argmax()
        seed_x, seed_y = seed // size, seed % size
        lower = (top[seed_x, seed_y] + front[seed_y] + side[seed_x]).max()
        columns = (bound >= lower).flatten().nonzero()[:, 0]  # increasing flat (x, y)
        best_score = torch.full((), -math.inf, device=top.device)
        best_index = torch.zeros((), dtype=torch.long, device=top.device)
        chunk = max(1, _CHUNK_ELEMENTS // size)
        for start in range(0, len(columns), chunk):
            col = columns[start:start + chunk]
            x, y = col // size, col % size
            score = (top[x, y][:, None] + front[y] + side[x]).flatten()  # (C * G,) in increasing (x, y, z)
            index = score.argmax()  # first maximum
            better = score[index] > best_score
            best_score = torch.where(better, score[index], best_score)
            best_index = torch.where(better, col[index // size] * size + index % size, best_index)
        return torch.stack([best_index // (size * size), (best_index // size) % size, best_index % size])

"""Benchmark of the observation pipeline: ``python -m benchmarks.renderer [--sizes 224 112] [--repeats 5]``.

Times, per sample (batch 1) and per batch of 8, on CPU and on CUDA when present: fusing five 128^2 RGB-D cameras
(an analytic tabletop scene), rendering the three virtual views at each size with ``OrthoRenderer``, the same with
``reference_render`` (the straightforward renderer: a z-buffer scatter per sample and view, then a second scatter
that picks the nearest point's index), and ``HeatmapTo3D`` on peaked (Gaussian target) and flat (worst case)
heatmaps. Every fast image is checked to equal the reference one.
"""
from __future__ import annotations

import argparse
import time
from typing import Callable

import torch
from torch import Tensor

from sam2act_ms.geometry.heatmap import HeatmapTo3D, gaussian_heatmaps
from sam2act_ms.geometry.pointcloud import CubeNormalizer, crop_to_bounds, fuse_cameras
from sam2act_ms.geometry.renderer import BACKGROUND_DEPTH, NUM_RENDER_CHANNELS, OrthoRenderer, pixel_location_channels
from tests.synthetic_scenes import TABLETOP_CAMERAS, tabletop_observation
from sam2act_ms.geometry.views import NUM_VIEWS, pixel_indices, view_depths


def splat_offsets(radius: int) -> list[tuple[int, int]]:
    """Pixel offsets (d_row, d_col) of a disk of ``radius`` pixels."""
    return [(dr, dc) for dr in range(-radius, radius + 1) for dc in range(-radius, radius + 1)
            if dr * dr + dc * dc <= radius * radius]


def reference_render(points: Tensor, rgb: Tensor, valid: Tensor | None, img_size: int,
                     splat_radius: int = 0) -> Tensor:
    """Per-sample, per-view z-buffer that splats each point onto its disk of pixels; same output and tie rule
    (nearest, then lowest point index) as OrthoRenderer."""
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


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _time(fns: list[Callable[[], object]], repeats: int, device: torch.device) -> list[float]:
    """Median wall time (ms) of each of ``fns`` after a warm-up call; calls are interleaved, so load changes on a
    shared machine hit all of them alike."""
    times: list[list[float]] = [[] for _ in fns]
    for fn in fns:
        fn()
    for _ in range(repeats):
        for fn, fn_times in zip(fns, times):
            _sync(device)
            start = time.perf_counter()
            fn()
            _sync(device)
            fn_times.append(1e3 * (time.perf_counter() - start))
    return [sorted(t)[len(t) // 2] for t in times]


def run(device: torch.device, sizes: list[int], batches: list[int], splat_radius: int, repeats: int) -> None:
    cameras = tuple(TABLETOP_CAMERAS)
    cube = CubeNormalizer()
    print(f"\n## {device.type}" + (f" ({torch.cuda.get_device_name(device)})" if device.type == "cuda"
                                  else f" ({torch.get_num_threads()} threads)"))
    print(f"{len(cameras)} cameras at 128^2, splat radius {splat_radius} px, median of {repeats}, ms per call\n")
    print("| batch | step | size | ours ms | reference ms | speed-up | identical |")
    print("|---:|---|---:|---:|---:|---:|---|")
    for batch in batches:
        obs = tabletop_observation(batch, 128, cameras)
        obs = {k: {c: {n: t.to(device) for n, t in d.items()} for c, d in v.items()} for k, v in obs.items()}

        def fuse() -> tuple[Tensor, Tensor, Tensor]:
            points, rgb, valid = fuse_cameras(obs, cameras)
            return cube.to_cube(points), rgb, crop_to_bounds(points, valid)

        (fuse_ms,) = _time([fuse], repeats, device)
        print(f"| {batch} | fuse + crop + normalise | - | {fuse_ms:.1f} | | | |")
        points, rgb, valid = fuse()
        for size in sizes:
            renderer = OrthoRenderer(size, splat_radius, device)
            ours = renderer.render(points, rgb, valid)
            reference = reference_render(points, rgb, valid, size, splat_radius)
            identical = torch.equal(ours, reference)
            ours_ms, ref_ms = _time([lambda: renderer.render(points, rgb, valid),
                                     lambda: reference_render(points, rgb, valid, size, splat_radius)], repeats, device)
            print(f"| {batch} | render 3 views | {size} | {ours_ms:.1f} | {ref_ms:.1f} | {ref_ms / ours_ms:.2f}x "
                  f"| {identical} |")
        targets = torch.rand(batch, 3, generator=torch.Generator().manual_seed(0)).to(device) * 1.6 - 0.8
        for size in sizes:
            lift = HeatmapTo3D(size, device=device)
            peaked = gaussian_heatmaps(targets, size).clamp(min=1e-12).log()
            flat = torch.zeros_like(peaked)
            peaked_ms, flat_ms = _time([lambda: lift(peaked), lambda: lift(flat)], repeats, device)
            print(f"| {batch} | heatmaps -> 3D, {size}^3 grid, peaked / flat heatmaps | {size} | {peaked_ms:.1f} "
                  f"/ {flat_ms:.1f} | | | |")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[224, 112], help="virtual view sizes (pixels)")
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--splat-radius", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--devices", nargs="+", default=None, help="default: cpu, plus cuda when present")
    args = parser.parse_args(argv)
    devices = args.devices or (["cpu"] + (["cuda"] if torch.cuda.is_available() else []))
    for name in devices:
        run(torch.device(name), args.sizes, args.batches, args.splat_radius, args.repeats)


if __name__ == "__main__":
    main()

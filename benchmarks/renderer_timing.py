"""The measurements of ``python -m benchmarks.renderer``: camera fusion, ``OrthoRenderer`` against
``reference_render`` (checked identical) and ``HeatmapTo3D`` on peaked and flat heatmaps, printed as a Markdown
table per device."""
from __future__ import annotations

import time
from typing import Callable

import torch
from torch import Tensor

from benchmarks.reference_renderer import reference_render
from sam2act_ms.geometry.heatmap import HeatmapTo3D, gaussian_heatmaps
from sam2act_ms.geometry.pointcloud import CubeNormalizer, crop_to_bounds, fuse_cameras
from sam2act_ms.geometry.renderer import OrthoRenderer
from tests.synthetic_scenes import TABLETOP_CAMERAS, tabletop_observation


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


def print_device_table(device: torch.device, sizes: list[int], batches: list[int], splat_radius: int,
                       repeats: int) -> None:
    """Time each step on ``device`` at each batch (and each virtual view size) and print the Markdown table."""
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

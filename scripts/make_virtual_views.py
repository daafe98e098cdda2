"""Draw docs/virtual_views.png: the five camera images of one ReopenDrawer-v1 state next to its three coarse and
three fine (x4 zoom on the open drawer's handle) virtual views, as RGB.

    python scripts/make_virtual_views.py [--seed 0] [--size 224] [--out docs/virtual_views.png]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
import torch

import tasks  # noqa: F401  (registers the MemoryBench envs)
from sam2act_ms.geometry import VIEWS, CubeNormalizer, OrthoRenderer, crop_to_bounds, fuse_cameras, zoom_in
from sam2act_ms.geometry.views import pixel_indices
from sam2act_ms.utils.image import encode_png
from sam2act_ms.utils.io import write_bytes_atomic

CAMERAS = ("front", "left_shoulder", "right_shoulder", "overhead", "wrist")
LABEL_HEIGHT = 22


def _tile(image: np.ndarray, label: str, size: int) -> np.ndarray:
    """uint8 RGB image -> (size + label, size, 3) tile with its label above."""
    tile = cv2.resize(image, (size, size), interpolation=cv2.INTER_NEAREST)
    header = np.full((LABEL_HEIGHT, size, 3), 255, np.uint8)
    cv2.putText(header, label, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([header, tile])


def _row(tiles: list[np.ndarray], width: int) -> np.ndarray:
    gap = np.full((tiles[0].shape[0], 6, 3), 255, np.uint8)
    parts = [p for t in tiles for p in (t, gap)][:-1]
    row = np.concatenate(parts, axis=1)
    return np.pad(row, ((0, 8), (0, width - row.shape[1]), (0, 0)), constant_values=255)


def _mark(image: np.ndarray, col: int, row: int) -> np.ndarray:
    """Draw a small ring around pixel (row, col)."""
    image = image.copy()
    radius = max(3, image.shape[0] // 40)
    cv2.circle(image, (col, row), radius, (255, 0, 255), 1, cv2.LINE_AA)
    return image


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, default=224, help="virtual view size in pixels")
    parser.add_argument("--coarse-splat", type=int, default=1, help="splat radius of the coarse views (pixels)")
    parser.add_argument("--fine-splat", type=int, default=3, help="splat radius of the fine views (pixels)")
    parser.add_argument("--out", type=Path, default=Path("docs/virtual_views.png"))
    args = parser.parse_args()

    env = gym.make("ReopenDrawer-v1", obs_mode="rgb+depth", render_backend="cpu")
    obs, _ = env.reset(seed=args.seed)
    task = env.unwrapped
    handle = task.handle_position(int(task.variation[0]))  # (1, 3) world
    env.close()

    points, rgb, valid = fuse_cameras(obs, CAMERAS)
    valid = crop_to_bounds(points, valid)
    cube = CubeNormalizer()
    cube_points, centre = cube.to_cube(points), cube.to_cube(handle)
    coarse = OrthoRenderer(args.size, args.coarse_splat).render(cube_points, rgb, valid)[0]
    fine_points = zoom_in(cube_points, centre)
    fine = OrthoRenderer(args.size, args.fine_splat).render(fine_points, rgb, valid)[0]
    coarse_px = pixel_indices(centre, args.size)
    fine_px = pixel_indices(zoom_in(centre, centre), args.size)

    def as_rgb(images: torch.Tensor, view: int) -> np.ndarray:
        return (images[view, 3:6].permute(1, 2, 0).clamp(0, 1).numpy() * 255).round().astype(np.uint8)

    tile = args.size
    camera_tiles = [_tile(obs["sensor_data"][c]["rgb"][0].numpy(), c, tile) for c in CAMERAS]
    width = 5 * tile + 4 * 6
    rows = [_row(camera_tiles, width)]
    for name, images, px, splat in (("coarse", coarse, coarse_px, args.coarse_splat),
                                    ("fine x4", fine, fine_px, args.fine_splat)):
        tiles = [_tile(_mark(as_rgb(images, v), int(px[0][0, v]), int(px[1][0, v])),
                       f"{name} {VIEWS[v]} (splat {splat})", tile) for v in range(len(VIEWS))]
        rows.append(_row(tiles, width))
    picture = np.concatenate(rows)
    caption = np.full((LABEL_HEIGHT + 4, width, 3), 255, np.uint8)
    cv2.putText(caption, f"ReopenDrawer-v1 seed {args.seed}: cameras (128 px), virtual views ({args.size} px); "
                "ring = open drawer's handle, also the zoom centre", (4, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                (0, 0, 0), 1, cv2.LINE_AA)
    picture = np.concatenate([caption, picture])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(args.out, encode_png(picture))
    print(f"wrote {args.out} ({picture.shape[1]}x{picture.shape[0]})")


if __name__ == "__main__":
    main()

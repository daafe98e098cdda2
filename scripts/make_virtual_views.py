"""Draw docs/virtual_views.png: the five camera images of one ReopenDrawer-v1 state next to its three coarse and
three fine (x4 zoom on the open drawer's handle) virtual views, as RGB.

    python scripts/make_virtual_views.py [seed=0] [size=224] [out=docs/virtual_views.png]
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from sam2act_ms.utils.cli import at_least, check_output_file, parse_command, setting

PROG = "scripts/make_virtual_views.py"
CAMERAS = ("front", "left_shoulder", "right_shoulder", "overhead", "wrist")
LABEL_HEIGHT = 22


@dataclass
class VirtualViewsConfig:
    seed: int = setting(0, help="the ReopenDrawer-v1 episode's seed")
    size: int = setting(224, help="virtual view size in pixels (also each tile's)")
    coarse_splat: int = setting(1, help="splat radius of the coarse views (pixels)")
    fine_splat: int = setting(3, help="splat radius of the fine views (pixels)")
    out: str = setting("docs/virtual_views.png", help="the PNG written")

    def check(self) -> None:
        at_least("seed", self.seed, 0)
        at_least("size", self.size, 1)
        at_least("coarse_splat", self.coarse_splat, 0)
        at_least("fine_splat", self.fine_splat, 0)
        check_output_file(self.out, "out")


def _tile(image: np.ndarray, label: str, size: int) -> np.ndarray:
    """uint8 RGB image -> (size + label, size, 3) tile with its label above."""
    import cv2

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
    import cv2

    image = image.copy()
    radius = max(3, image.shape[0] // 40)
    cv2.circle(image, (col, row), radius, (255, 0, 255), 1, cv2.LINE_AA)
    return image


def virtual_views_picture(config: VirtualViewsConfig) -> np.ndarray:
    """(H, W, 3) uint8: a caption, the camera row, the coarse views' row and the fine views' row."""
    import cv2
    import gymnasium as gym

    import tasks.envs  # noqa: F401  (registers the task pack)
    from sam2act_ms.geometry import VIEWS, CubeNormalizer, OrthoRenderer, crop_to_bounds, fuse_cameras, zoom_in
    from sam2act_ms.geometry.views import pixel_indices

    env = gym.make("ReopenDrawer-v1", obs_mode="rgb+depth", render_backend="cpu")
    obs, _ = env.reset(seed=config.seed)
    task = env.unwrapped
    handle = task.handle_position(int(task.variation[0]))  # (1, 3) world
    env.close()

    points, rgb, valid = fuse_cameras(obs, CAMERAS)
    valid = crop_to_bounds(points, valid)
    cube = CubeNormalizer()
    cube_points, centre = cube.to_cube(points), cube.to_cube(handle)
    coarse = OrthoRenderer(config.size, config.coarse_splat).render(cube_points, rgb, valid)[0]
    fine_points = zoom_in(cube_points, centre)
    fine = OrthoRenderer(config.size, config.fine_splat).render(fine_points, rgb, valid)[0]
    coarse_px = pixel_indices(centre, config.size)
    fine_px = pixel_indices(zoom_in(centre, centre), config.size)

    def as_rgb(images, view: int) -> np.ndarray:
        return (images[view, 3:6].permute(1, 2, 0).clamp(0, 1).numpy() * 255).round().astype(np.uint8)

    tile = config.size
    camera_tiles = [_tile(obs["sensor_data"][c]["rgb"][0].numpy(), c, tile) for c in CAMERAS]
    width = 5 * tile + 4 * 6
    rows = [_row(camera_tiles, width)]
    for name, images, px, splat in (("coarse", coarse, coarse_px, config.coarse_splat),
                                    ("fine x4", fine, fine_px, config.fine_splat)):
        tiles = [_tile(_mark(as_rgb(images, v), int(px[0][0, v]), int(px[1][0, v])),
                       f"{name} {VIEWS[v]} (splat {splat})", tile) for v in range(len(VIEWS))]
        rows.append(_row(tiles, width))
    picture = np.concatenate(rows)
    caption = np.full((LABEL_HEIGHT + 4, width, 3), 255, np.uint8)
    cv2.putText(caption, f"ReopenDrawer-v1 seed {config.seed}: cameras (128 px), virtual views ({config.size} px); "
                "ring = open drawer's handle, also the zoom centre", (4, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([caption, picture])


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, VirtualViewsConfig, argv)
    from sam2act_ms.utils.image import encode_png
    from sam2act_ms.utils.io import write_bytes_atomic

    picture = virtual_views_picture(config)
    write_bytes_atomic(config.out, encode_png(picture))
    print(f"wrote {config.out} ({picture.shape[1]}x{picture.shape[0]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

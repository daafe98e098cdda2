"""The closed loop's pictures: per episode a strip of the front camera at every keyframe step, and per task
``gallery_<task>.png``, the strips of its first ``GALLERY_EPISODES`` episodes one below another."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from eval.records import episode_strip_path
from sam2act_ms.utils.io import write_bytes_atomic

GALLERY_EPISODES = 2


def strip_picture(frames: list[np.ndarray], label: str, per_row: int = 13) -> np.ndarray:
    """Front-camera images (H, W, 3+) of one episode in rows of ``per_row``, each numbered with its keyframe step,
    under a header with ``label`` -> (16 + rows * H, min(per_row, len(frames)) * W, 3) uint8."""
    import cv2

    from sam2act_ms.utils.image import tile

    panels = []
    for i, frame in enumerate(frames):
        image = np.ascontiguousarray(frame[..., :3]).copy()
        cv2.putText(image, str(i), (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1, cv2.LINE_AA)
        panels.append(image)
    strip = tile(panels, columns=min(per_row, len(panels)), fill=0)
    header = np.zeros((16, strip.shape[1], 3), np.uint8)
    cv2.putText(header, label, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([header, strip], axis=0)


def write_png(path: Path, rgb: np.ndarray) -> None:
    from sam2act_ms.utils.image import encode_png

    write_bytes_atomic(path, encode_png(rgb))


def read_png(path: Path) -> np.ndarray:
    """-> (H, W, 3) uint8 RGB."""
    import cv2

    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"{path} is not a readable PNG")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def write_gallery(out: Path, task: str, seeds: list[int], stale: bool) -> None:
    """``<out>/gallery_<task>.png``: the strips of the episodes ``seeds`` one below another, written when it is
    missing or ``stale`` (one of them ran again) and every strip is there (a folder from before the strips were
    kept has its gallery and keeps it)."""
    gallery = out / f"gallery_{task}.png"
    paths = [episode_strip_path(out, task, seed) for seed in seeds]
    if (gallery.exists() and not stale) or not paths or not all(p.exists() for p in paths):
        return
    strips = [read_png(p) for p in paths]
    width = max(s.shape[1] for s in strips)
    padded = [np.pad(s, ((0, 0), (0, width - s.shape[1]), (0, 0))) for s in strips]
    write_png(gallery, np.concatenate(padded, axis=0))

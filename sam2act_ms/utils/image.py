"""Pictures for people: tiling RGB frames into one sheet and encoding PNGs (every gallery and training picture
goes through these two)."""
from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np
import torch
from torchvision.utils import make_grid


def tile(images: Sequence[np.ndarray], columns: int, padding: int = 0, fill: int = 255) -> np.ndarray:
    """Equal-size (H, W, 3) uint8 frames -> one (rows*H, columns*W, 3) sheet, row-major, ``padding`` pixels of
    grey level ``fill`` between them (``torchvision.utils.make_grid``); a short last row is filled."""
    if not images:
        raise ValueError("tile: no images")
    batch = torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2)  # (N, 3, H, W)
    grid = make_grid(batch, nrow=columns, padding=padding, pad_value=fill)
    if padding:  # make_grid pads the outer border too; keep the separators only
        grid = grid[:, padding:-padding, padding:-padding]
    return np.ascontiguousarray(grid.permute(1, 2, 0).numpy())


def encode_png(rgb: np.ndarray, compression: int = 3) -> bytes:
    """(H, W, 3) uint8 RGB -> PNG bytes."""
    ok, buffer = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR),
                              [cv2.IMWRITE_PNG_COMPRESSION, compression])
    if not ok:
        raise ValueError(f"could not encode a {rgb.shape} {rgb.dtype} image as PNG")
    return buffer.tobytes()

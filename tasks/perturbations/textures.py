"""Procedural texture library: seamless, seeded RGB textures made with numpy, cached as PNG files.

There are no texture downloads here, so the Colosseum texture factors draw from this library instead of its
212 photographs. Texture ``i`` is a pure function of ``i`` (family ``i % len(FAMILIES)``, parameters from
``numpy.random.default_rng([LIBRARY_SEED, i])``) and tiles without seams: every pattern is periodic over the
image, so repeating it on the table, floor or walls shows no edges.

The PNGs are written once, atomically, under :func:`texture_cache_dir` (``$SAM2ACT_TEXTURE_DIR``, or
``~/.cache/sam2act-ms/textures``). File names carry :data:`LIBRARY_VERSION`, so a change to the generator
never reuses stale images.
"""
from __future__ import annotations

import colorsys
import os
from pathlib import Path
from typing import Callable

import numpy as np

from sam2act_ms.utils.io import write_bytes_atomic

NUM_TEXTURES = 60
TEXTURE_SIZE = 256
LIBRARY_SEED = 20240611
LIBRARY_VERSION = 1
CACHE_ENV_VAR = "SAM2ACT_TEXTURE_DIR"

Image = np.ndarray  # (H, W, 3) float in [0, 1]


def texture_cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV_VAR) or Path.home() / ".cache" / "sam2act-ms" / "textures")


# ---------------------------------------------------------------------- building blocks
def _grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    """(size, size) coordinates u (columns) and v (rows) in [0, 1)."""
    t = np.arange(size) / size
    return np.meshgrid(t, t)


def _periodic_noise(rng: np.random.Generator, size: int, cells: int) -> np.ndarray:
    """(size, size) smooth value noise in [0, 1] on a ``cells`` x ``cells`` lattice that wraps around."""
    lattice = rng.random((cells, cells))
    pos = np.arange(size) * cells / size
    i0 = np.floor(pos).astype(int)
    frac = pos - i0
    frac = frac * frac * (3 - 2 * frac)
    i1 = (i0 + 1) % cells
    rows0 = lattice[i0][:, i0] * (1 - frac)[None, :] + lattice[i0][:, i1] * frac[None, :]
    rows1 = lattice[i1][:, i0] * (1 - frac)[None, :] + lattice[i1][:, i1] * frac[None, :]
    return rows0 * (1 - frac)[:, None] + rows1 * frac[:, None]


def _fractal_noise(rng: np.random.Generator, size: int, base_cells: int, octaves: int = 4) -> np.ndarray:
    """(size, size) fractal (sum of octaves) periodic noise, normalised to [0, 1]."""
    total = np.zeros((size, size))
    amplitude = 1.0
    for octave in range(octaves):
        cells = min(base_cells * 2**octave, size)
        total += amplitude * _periodic_noise(rng, size, cells)
        amplitude *= 0.5
    total -= total.min()
    return total / max(total.max(), 1e-9)


def _random_color(rng: np.random.Generator, saturation=(0.35, 0.95), value=(0.25, 0.95)) -> np.ndarray:
    return np.array(colorsys.hsv_to_rgb(rng.random(), rng.uniform(*saturation), rng.uniform(*value)))


def _two_colors(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A dark and a light colour far enough apart that the pattern stays visible."""
    dark = _random_color(rng, value=(0.1, 0.45))
    light = _random_color(rng, value=(0.7, 1.0))
    return dark, light


def _mix(t: np.ndarray, a: np.ndarray, b: np.ndarray) -> Image:
    """Blend colours a (t = 0) and b (t = 1) per pixel: (H, W, 3)."""
    return a[None, None] * (1 - t[..., None]) + b[None, None] * t[..., None]


def _wave_vector(rng: np.random.Generator, low: int, high: int) -> tuple[int, int]:
    """Integer wave numbers (periodic over the image) with |k| in [low, high]."""
    while True:
        kx, ky = rng.integers(-high, high + 1, size=2)
        if low <= np.hypot(kx, ky) <= high:
            return int(kx), int(ky)


# ---------------------------------------------------------------------- families
def _noise(rng, size) -> Image:
    a, b = _two_colors(rng)
    return _mix(_fractal_noise(rng, size, int(rng.integers(3, 9))), a, b)


def _stripes(rng, size) -> Image:
    u, v = _grid(size)
    kx, ky = _wave_vector(rng, 3, 14)
    phase = (kx * u + ky * v) % 1.0
    duty = rng.uniform(0.3, 0.7)
    a, b = _two_colors(rng)
    return _mix((phase < duty).astype(float), a, b)


def _checkers(rng, size) -> Image:
    u, v = _grid(size)
    n = int(rng.choice([2, 4, 6, 8, 12, 16]))
    cells = (np.floor(u * n) + np.floor(v * n)) % 2
    a, b = _two_colors(rng)
    return _mix(cells, a, b)


def _marble(rng, size) -> Image:
    u, v = _grid(size)
    kx, ky = _wave_vector(rng, 1, 4)
    turbulence = _fractal_noise(rng, size, 4, octaves=5)
    veins = np.abs(np.sin(2 * np.pi * (kx * u + ky * v) + rng.uniform(4, 10) * turbulence))
    veins = veins ** rng.uniform(0.3, 0.8)
    a, b = _two_colors(rng)
    return _mix(veins, a, b)


def _wood(rng, size) -> Image:
    u, v = _grid(size)
    # Rings of a periodic "distance": sums of sines keep the image seamless.
    rings = np.sin(2 * np.pi * u) + np.sin(2 * np.pi * v) * rng.uniform(0.2, 1.0)
    grain = _fractal_noise(rng, size, 8, octaves=3)
    t = (rings * rng.uniform(1.5, 3.0) + 0.8 * grain) % 1.0
    base = _random_color(rng, saturation=(0.4, 0.8), value=(0.35, 0.7))
    return _mix(t**2, base * 0.55, np.clip(base * 1.35, 0, 1))


def _dots(rng, size) -> Image:
    u, v = _grid(size)
    n = int(rng.choice([3, 4, 6, 8, 10]))
    du = (u * n) % 1.0 - 0.5
    dv = (v * n + (np.floor(u * n) % 2) * 0.5 * rng.integers(0, 2)) % 1.0 - 0.5
    radius = rng.uniform(0.18, 0.42)
    a, b = _two_colors(rng)
    return _mix((np.hypot(du, dv) < radius).astype(float), a, b)


def _cells(rng, size) -> Image:
    """Voronoi cells with a random colour each, on a torus so the pattern tiles."""
    u, v = _grid(size)
    n = int(rng.integers(6, 24))
    points = rng.random((n, 2))
    colors = np.stack([_random_color(rng) for _ in range(n)])
    du = np.abs(u[..., None] - points[:, 0])
    dv = np.abs(v[..., None] - points[:, 1])
    dist = np.hypot(np.minimum(du, 1 - du), np.minimum(dv, 1 - dv))
    order = np.sort(dist, axis=-1)
    image = colors[np.argmin(dist, axis=-1)]
    border = (order[..., 1] - order[..., 0]) < 0.012
    image[border] *= 0.25
    return image


def _bricks(rng, size) -> Image:
    u, v = _grid(size)
    rows = int(rng.choice([4, 6, 8, 12]))
    cols = rows // 2
    row = np.floor(v * rows)
    x = (u * cols + 0.5 * (row % 2)) % 1.0
    y = (v * rows) % 1.0
    mortar = (x < 0.06) | (y < 0.1)
    brick = _random_color(rng, saturation=(0.4, 0.9), value=(0.35, 0.8))
    joint = _random_color(rng, saturation=(0.0, 0.2), value=(0.75, 0.95))
    shade = 0.85 + 0.3 * _fractal_noise(rng, size, 16, octaves=2)
    image = brick[None, None] * shade[..., None]
    image[mortar] = joint
    return np.clip(image, 0, 1)


def _zigzag(rng, size) -> Image:
    u, v = _grid(size)
    n = int(rng.integers(3, 10))
    amplitude = rng.uniform(0.3, 1.0)
    tri = np.abs((u * n * 2) % 2 - 1)  # triangle wave along u, periodic
    phase = (v * int(rng.integers(3, 12)) + amplitude * tri) % 1.0
    a, b = _two_colors(rng)
    return _mix((phase < 0.5).astype(float), a, b)


def _plaid(rng, size) -> Image:
    u, v = _grid(size)
    wide, narrow = int(rng.integers(2, 7)), int(rng.integers(6, 16))

    def bands(t: np.ndarray) -> np.ndarray:
        return ((t * wide) % 1.0 < 0.35) + 0.5 * ((t * narrow) % 1.0 < 0.15)

    t = np.clip((bands(u) + bands(v)) / 2.5, 0, 1)
    return _mix(t, _random_color(rng, value=(0.2, 0.5)), _random_color(rng, value=(0.6, 1.0)))


def _diamonds(rng, size) -> Image:
    u, v = _grid(size)
    n = int(rng.integers(2, 9))
    du = np.abs((u * n) % 1.0 - 0.5)
    dv = np.abs((v * n) % 1.0 - 0.5)
    levels = int(rng.integers(2, 5))
    t = np.floor((du + dv) * levels * 2) % 2
    a, b = _two_colors(rng)
    return _mix(t, a, b)


def _granite(rng, size) -> Image:
    base = _random_color(rng, saturation=(0.05, 0.5), value=(0.3, 0.8))
    speckle = rng.random((size, size))
    image = base[None, None] * (0.75 + 0.5 * _fractal_noise(rng, size, 16, octaves=3))[..., None]
    image[speckle > 0.93] = _random_color(rng, value=(0.05, 0.3))
    image[speckle < 0.04] = _random_color(rng, saturation=(0.0, 0.3), value=(0.85, 1.0))
    return np.clip(image, 0, 1)


FAMILIES: dict[str, Callable[[np.random.Generator, int], Image]] = {
    "noise": _noise, "stripes": _stripes, "checkers": _checkers, "marble": _marble, "wood": _wood,
    "dots": _dots, "cells": _cells, "bricks": _bricks, "zigzag": _zigzag, "plaid": _plaid,
    "diamonds": _diamonds, "granite": _granite,
}
_FAMILY_NAMES = tuple(FAMILIES)


# ---------------------------------------------------------------------- public API
def texture_family(index: int) -> str:
    _check_index(index)
    return _FAMILY_NAMES[index % len(_FAMILY_NAMES)]


def make_texture(index: int, size: int = TEXTURE_SIZE) -> np.ndarray:
    """(size, size, 3) uint8 RGB image of texture ``index`` (0 <= index < NUM_TEXTURES), deterministic."""
    _check_index(index)
    rng = np.random.default_rng([LIBRARY_SEED, index])
    image = FAMILIES[texture_family(index)](rng, size)
    return np.round(np.clip(image, 0.0, 1.0) * 255).astype(np.uint8)


def texture_path(index: int, repeat: int = 1) -> Path:
    """Path of texture ``index`` tiled ``repeat`` x ``repeat`` times, as a PNG written atomically on first use.

    Tiling is for surfaces whose UV coordinates span the texture once (the table top, the floor).
    """
    _check_index(index)
    if not (isinstance(repeat, int) and repeat >= 1):
        raise ValueError(f"repeat must be an integer >= 1, got {repeat!r}")
    tiling = "" if repeat == 1 else f"_x{repeat}"
    path = texture_cache_dir() / f"v{LIBRARY_VERSION}_{index:03d}_{texture_family(index)}{tiling}.png"
    if not path.is_file():
        import cv2  # here, not at the top: the command lines read the factor names before they import OpenCV

        image = np.tile(make_texture(index), (repeat, repeat, 1))
        ok, buffer = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        if not ok:
            raise RuntimeError(f"could not encode texture {index} as PNG")
        write_bytes_atomic(path, buffer.tobytes())
    return path


def _check_index(index: int) -> None:
    if not (isinstance(index, (int, np.integer)) and 0 <= index < NUM_TEXTURES):
        raise ValueError(f"texture index {index!r} out of range: allowed integers 0..{NUM_TEXTURES - 1}")

"""Per-episode draws of the perturbation factors: pure functions of (config, factors, episode key).

Every factor draws from its own generator, seeded by (episode seed, unseeded-reset count, factor name). It
never touches the task's ``_batched_episode_rng``, so for a given seed the unperturbed part of the scene (the
variation, the button and object positions) is the same under every factor, and a factor draws the same
values whether it runs alone or as part of ``all``.
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numpy as np

from tasks.perturbations.config import ObjectGroup, TaskPerturbationConfig
from tasks.perturbations.textures import NUM_TEXTURES

RGB = tuple[float, float, float]

# Colosseum's object colour library (colosseum/variations/const.py): 20 named colours.
COLOR_LIBRARY: dict[str, RGB] = {
    "red": (1.0, 0.0, 0.0), "maroon": (0.5, 0.0, 0.0), "lime": (0.0, 1.0, 0.0), "green": (0.0, 0.5, 0.0),
    "blue": (0.0, 0.0, 1.0), "navy": (0.0, 0.0, 0.5), "yellow": (1.0, 1.0, 0.0), "cyan": (0.0, 1.0, 1.0),
    "magenta": (1.0, 0.0, 1.0), "silver": (0.75, 0.75, 0.75), "gray": (0.5, 0.5, 0.5), "orange": (1.0, 0.5, 0.0),
    "olive": (0.5, 0.5, 0.0), "purple": (0.5, 0.0, 0.5), "teal": (0.0, 0.5, 0.5), "azure": (0.0, 0.5, 1.0),
    "violet": (0.5, 0.0, 1.0), "rose": (1.0, 0.0, 0.5), "black": (0.0, 0.0, 0.0), "white": (1.0, 1.0, 1.0),
}
DISTRACTOR_SHAPES = ("box", "sphere", "cylinder", "capsule")
_PLACEMENT_TRIES = 500


@dataclass(frozen=True)
class DistractorSpec:
    """One primitive distractor. ``dims``: box (hx, hy, hz); sphere (r,); cylinder (r, half height), standing;
    capsule (r, half length), lying along its yawed x axis."""

    shape: str
    dims: tuple[float, ...]
    color: RGB
    xy: tuple[float, float]
    yaw: float

    @property
    def footprint_radius(self) -> float:
        """Radius of a circle around ``xy`` that holds the whole footprint on the table, at any yaw."""
        if self.shape == "box":
            return float(np.hypot(self.dims[0], self.dims[1]))
        if self.shape == "capsule":
            return self.dims[0] + self.dims[1]
        return self.dims[0]

    @property
    def rest_height(self) -> float:
        """z of the centre when it rests on the table top (z = 0)."""
        if self.shape == "box":
            return self.dims[2]
        if self.shape == "cylinder":
            return self.dims[1]
        return self.dims[0]


@dataclass(frozen=True)
class CameraOffset:
    position: tuple[float, float, float]
    """metres, added to the camera position in the world frame"""
    euler: tuple[float, float, float]
    """radians, "xyz" rotation applied in the camera's own frame"""


@dataclass(frozen=True)
class EpisodePerturbation:
    """What every active factor drew for one episode; fields of inactive factors stay empty / None."""

    factors: tuple[str, ...] = ()
    colors: dict[str, RGB] = field(default_factory=dict)
    textures: dict[str, int] = field(default_factory=dict)
    scales: dict[str, float] = field(default_factory=dict)
    masses: dict[str, float] = field(default_factory=dict)
    friction: float | None = None
    light_color: RGB | None = None
    table_color: RGB | None = None
    table_texture: int | None = None
    background_texture: int | None = None
    camera_offsets: dict[str, CameraOffset] = field(default_factory=dict)
    distractors: tuple[DistractorSpec, ...] = ()


def factor_rng(seed: int, reset_index: int, factor: str) -> np.random.Generator:
    """The generator of ``factor`` for the episode keyed (seed, reset_index); crc32 keeps names stable."""
    return np.random.default_rng([int(seed) % 2**63, int(reset_index), zlib.crc32(factor.encode())])


def _per_object(rng: np.random.Generator, group: ObjectGroup, draw) -> dict:
    if group.same:
        value = draw(rng)
        return {name: value for name in group.objects}
    return {name: draw(rng) for name in group.objects}


def _library_color(rng: np.random.Generator) -> RGB:
    return COLOR_LIBRARY[list(COLOR_LIBRARY)[int(rng.integers(len(COLOR_LIBRARY)))]]


def _uniform_rgb(rng: np.random.Generator, low_high: tuple[float, float]) -> RGB:
    return tuple(float(v) for v in rng.uniform(*low_high, size=3))


def _distractors(rng: np.random.Generator, config: TaskPerturbationConfig) -> tuple[DistractorSpec, ...]:
    cfg = config.distractor
    lo, hi = cfg.half_size
    placed: list[DistractorSpec] = []
    for area in cfg.areas:
        for _ in range(cfg.per_area):
            shape = DISTRACTOR_SHAPES[int(rng.integers(len(DISTRACTOR_SHAPES)))]
            if shape == "box":
                dims = tuple(float(v) for v in rng.uniform(lo, hi, size=3))
            elif shape == "sphere":
                dims = (float(rng.uniform(lo, hi)),)
            elif shape == "cylinder":
                dims = (float(rng.uniform(lo, hi)), float(rng.uniform(lo, hi)))
            else:
                dims = (float(rng.uniform(lo, 0.75 * hi)), float(rng.uniform(lo, hi)))
            color = _uniform_rgb(rng, (0.0, 1.0))
            yaw = float(rng.uniform(-np.pi, np.pi))
            spec = _fit(DistractorSpec(shape, dims, color, (0.0, 0.0), yaw), area)
            placed.append(_place(rng, spec, area, placed, cfg.min_gap))
    return tuple(placed)


def _fit(spec: DistractorSpec, area) -> DistractorSpec:
    """``spec`` scaled down (its shape kept) until its footprint fits across the narrower side of ``area``; as it
    was when it fits already. A capsule drawn near the top of ``half_size`` spans up to 0.12 m, wider than an area
    between a task's objects may be; the check on the config (``distractor area ... narrower than``) keeps the
    smallest distractor inside every area."""
    room = min(area[1] - area[0], area[3] - area[2]) / 2
    r = spec.footprint_radius
    if r <= room:
        return spec
    scale = room / r * (1 - 1e-6)  # just inside, so that rounding leaves _place a range to draw from
    return DistractorSpec(spec.shape, tuple(d * scale for d in spec.dims), spec.color, spec.xy, spec.yaw)


def _place(rng, spec: DistractorSpec, area, placed: list[DistractorSpec], min_gap: float) -> DistractorSpec:
    """``spec`` moved to a uniform point of ``area`` where its footprint stays inside and clear of ``placed``."""
    r = spec.footprint_radius
    x_min, x_max, y_min, y_max = area
    for _ in range(_PLACEMENT_TRIES):
        xy = (float(rng.uniform(x_min + r, x_max - r)), float(rng.uniform(y_min + r, y_max - r)))
        if all(np.hypot(xy[0] - o.xy[0], xy[1] - o.xy[1]) >= r + o.footprint_radius + min_gap for o in placed):
            return DistractorSpec(spec.shape, spec.dims, spec.color, xy, spec.yaw)
    raise RuntimeError(f"could not place {len(placed) + 1} distractors {min_gap} m apart in area {area}; "
                       f"make the areas larger or the distractors fewer")


def draw_episode(config: TaskPerturbationConfig, factors: tuple[str, ...], seed: int,
                 reset_index: int = 0) -> EpisodePerturbation:
    """Everything the active ``factors`` draw for the episode keyed by (``seed``, ``reset_index``)."""
    out: dict = dict(factors=tuple(factors), colors={}, textures={}, scales={}, masses={}, camera_offsets={})
    mo, ro = config.manipulated, config.receiving
    for factor in factors:
        rng = factor_rng(seed, reset_index, factor)
        if factor in ("mo_color", "ro_color"):
            out["colors"].update(_per_object(rng, mo if factor == "mo_color" else ro, _library_color))
        elif factor in ("mo_texture", "ro_texture"):
            group = mo if factor == "mo_texture" else ro
            out["textures"].update(_per_object(rng, group, lambda r: int(r.integers(NUM_TEXTURES))))
        elif factor in ("mo_size", "ro_size"):
            group = mo if factor == "mo_size" else ro
            out["scales"].update(_per_object(rng, group, lambda r: float(r.uniform(*group.size))))
        elif factor == "object_mass":
            out["masses"].update(_per_object(rng, mo, lambda r: float(r.uniform(*config.object_mass))))
        elif factor == "object_friction":
            out["friction"] = float(rng.uniform(*config.object_friction))
        elif factor == "light_color":
            out["light_color"] = _uniform_rgb(rng, config.light_color)
        elif factor == "table_color":
            out["table_color"] = _uniform_rgb(rng, config.table_color)
        elif factor == "table_texture":
            out["table_texture"] = int(rng.integers(NUM_TEXTURES))
        elif factor == "background_texture":
            out["background_texture"] = int(rng.integers(NUM_TEXTURES))
        elif factor == "camera_pose":
            cam = config.camera_pose
            out["camera_offsets"] = {
                name: CameraOffset(tuple(float(v) for v in rng.uniform(-cam.position, cam.position, 3)),
                                   tuple(float(v) for v in rng.uniform(-cam.euler, cam.euler, 3)))
                for name in cam.cameras
            }
        elif factor == "distractor":
            out["distractors"] = _distractors(rng, config)
        else:
            raise ValueError(f"no draw for factor {factor!r}")
    return EpisodePerturbation(**out)

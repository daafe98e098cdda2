"""Per-task Colosseum configuration: ``configs/colosseum/<task>.yaml`` (e.g. ``put_block_back.yaml``).

Each task names its manipulated (MO) and receiving (RO) objects by their scene names, and gives the ranges the
factors draw from. Which factors apply follows from the file: MO factors need manipulated objects, RO factors
receiving objects, ``object_mass`` a mass range, ``distractor`` spawn areas; ``not_applicable`` rules out more,
with the reason that is reported when someone asks for them.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from sam2act_ms.utils.config import load_config
from tasks.perturbations.factors import FACTORS

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs" / "colosseum"
COLOSSEUM_SIZE_BOUNDS = (0.5, 1.5)
Range = tuple[float, float]


@dataclass
class ObjectGroup:
    objects: tuple[str, ...] = ()
    """scene names of actors or articulations (``env.scene.actors`` / ``env.scene.articulations``)"""
    same: bool = False
    """one draw shared by every object of the group (keeps look-alike objects alike: a memory cue must not
    appear just because two identical blocks got different colours)"""
    size: Range = (0.75, 1.25)
    """uniform scale factor of the object's geometry (``mo_size`` / ``ro_size``)"""


@dataclass
class CameraPoseRange:
    cameras: tuple[str, ...] = ("front", "left_shoulder", "right_shoulder")
    position: float = 0.10
    """metres, uniform in [-position, position] per world axis"""
    euler: float = 0.05
    """radians, uniform in [-euler, euler] per axis of the camera's own frame"""


@dataclass
class DistractorConfig:
    per_area: int = 2
    areas: list[list[float]] = field(default_factory=list)
    """(x_min, x_max, y_min, y_max) boxes on the table top, clear of the task objects and the demonstrator"""
    half_size: Range = (0.015, 0.04)
    """metres: half extents (box), radius (sphere, cylinder, capsule), half height or half length"""
    min_gap: float = 0.05
    """metres of free space between the footprints of any two distractors"""


@dataclass
class TaskPerturbationConfig:
    task: str
    manipulated: ObjectGroup = field(default_factory=ObjectGroup)
    receiving: ObjectGroup = field(default_factory=ObjectGroup)
    object_mass: Range | None = None
    """kg, uniform, of each manipulated object (articulations: of each movable link)"""
    object_friction: Range = (0.75, 1.0)
    """static and dynamic friction of the manipulated objects' collision shapes, one draw shared by all"""
    light_color: Range = (0.0, 0.5)
    """per RGB channel, one colour shared by every light"""
    table_color: Range = (0.25, 1.0)
    camera_pose: CameraPoseRange = field(default_factory=CameraPoseRange)
    distractor: DistractorConfig = field(default_factory=DistractorConfig)
    not_applicable: dict[str, str] = field(default_factory=dict)
    """factor -> why it does not apply to this task"""

    def validate(self) -> None:
        where = f"colosseum config of {self.task}"
        overlap = set(self.manipulated.objects) & set(self.receiving.objects)
        if overlap:
            raise ValueError(f"{where}: objects {sorted(overlap)} are both manipulated and receiving")
        for name, group in (("manipulated", self.manipulated), ("receiving", self.receiving)):
            lo, hi = group.size
            if not COLOSSEUM_SIZE_BOUNDS[0] <= lo <= hi <= COLOSSEUM_SIZE_BOUNDS[1]:
                raise ValueError(f"{where}: {name}.size {group.size} must satisfy "
                                 f"{COLOSSEUM_SIZE_BOUNDS[0]} <= low <= high <= {COLOSSEUM_SIZE_BOUNDS[1]}")
        for name in ("object_mass", "object_friction", "light_color", "table_color"):
            value = getattr(self, name)
            if value is not None and not (len(value) == 2 and 0.0 <= value[0] <= value[1]):
                raise ValueError(f"{where}: {name} must be [low, high] with 0 <= low <= high, got {value}")
        for area in self.distractor.areas:
            if len(area) != 4 or area[0] >= area[1] or area[2] >= area[3]:
                raise ValueError(f"{where}: distractor area {area} must be [x_min, x_max, y_min, y_max]")
            smallest = 4 * self.distractor.half_size[0]  # a capsule at half_size's low end: 2 x (r + half length)
            if min(area[1] - area[0], area[3] - area[2]) < smallest:
                raise ValueError(f"{where}: distractor area {area} is narrower than {smallest:.3f} m, the footprint "
                                 f"of the smallest distractor (4 x distractor.half_size low)")
        unknown = sorted(set(self.not_applicable) - set(FACTORS))
        if unknown:
            raise ValueError(f"{where}: not_applicable names unknown factor(s) {unknown}; valid: {', '.join(FACTORS)}")

    def applicability(self) -> tuple[tuple[str, ...], dict[str, str]]:
        """(applicable factors in FACTORS order, {factor: reason} for the others)."""
        reasons = dict(self.not_applicable)
        if not self.manipulated.objects:
            for name in ("mo_color", "mo_texture", "mo_size", "object_mass", "object_friction"):
                reasons.setdefault(name, "the task declares no manipulated objects")
        if not self.receiving.objects:
            for name in ("ro_color", "ro_texture", "ro_size"):
                reasons.setdefault(name, "the task declares no receiving objects")
        if self.object_mass is None:
            reasons.setdefault("object_mass", "the task gives no mass range")
        if not self.distractor.areas or self.distractor.per_area < 1:
            reasons.setdefault("distractor", "the task gives no distractor spawn areas")
        return tuple(f for f in FACTORS if f not in reasons), reasons


def config_name(env_id: str) -> str:
    """``PutBlockBack-v1`` -> ``put_block_back``."""
    stem = env_id.rsplit("-v", 1)[0]
    return re.sub(r"(?<!^)(?=[A-Z])", "_", stem).lower()


def load_task_config(env_id: str, path: str | Path | None = None) -> TaskPerturbationConfig:
    """The Colosseum config of ``env_id``: ``path`` if given, else ``configs/colosseum/<task>.yaml``."""
    path = Path(path) if path is not None else CONFIG_DIR / f"{config_name(env_id)}.yaml"
    if not path.is_file():
        available = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))
        raise FileNotFoundError(f"no Colosseum config for {env_id} at {path}; configured tasks: {available}")
    config = load_config(TaskPerturbationConfig, path)
    if config.task != env_id:
        raise ValueError(f"{path} configures task {config.task!r}, not {env_id!r}")
    config.validate()
    return config


def applicable_factors(env_id: str) -> tuple[str, ...]:
    """The factors that apply to ``env_id`` according to its Colosseum config (machine readable)."""
    return load_task_config(env_id).applicability()[0]

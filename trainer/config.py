"""The settings both stages share (data, optimizer, run), the YAML loader of a stage config, and the input checks
made before anything is built."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sam2act_ms.data.seeds import VALIDATION_SEED_START
from sam2act_ms.data.task_ids import DEMONSTRATOR_TASKS, MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import InputError, MissingInputError, check_output_dir, setting
from sam2act_ms.utils.config import apply_overrides, from_dict, load_yaml, to_dict
from sam2act_ms.utils.device import DEVICES


@dataclass
class DataConfig:
    demos: str = setting("data/demos", help="demos root (tasks.generate's out): <demos>/<task>/episodes")
    tasks: list[str] = setting(factory=lambda: list(MEMORYBENCH_TASKS), help="the tasks trained on, together")
    replay: str = setting("data/replay", help="where the memory-mapped keyframe replay is built (once, by rank 0)")
    episodes_per_task: int | None = setting(None, help="the first N successful episodes per task, by seed; null: all")
    starts_every: int = setting(10, help="dense start frames every N states (a multiple of the demos' obs_every)")
    chain_fraction: float | None = setting(0.75, help="stage 1: share of keyframe-chain states per task; null: as "
                                                      "stored")
    task_uniform: bool = setting(True, help="stage 1: every task drawn equally often")
    eval_demos: str | None = setting(None, help="validation demos root (<root>/<task>/episodes) for "
                                                "run.eval_every's metrics")
    eval_episodes: int | None = setting(None, help="the first N validation episodes per task; null: all")


@dataclass
class OptimConfig:
    """LAMB (the paper's optimizer, timm's pure-PyTorch implementation) or AdamW, with RVT-2's linear warm-up +
    cosine schedule."""

    name: str = setting("lamb", help="lamb or adamw")
    lr_per_sample: float = setting(1.25e-5, help="lr = lr_per_sample x global batch size, as RVT-2 / SAM2Act "
                                                 "scale it")
    weight_decay: float = setting(1e-4, help="decoupled weight decay")
    betas: tuple[float, float] = setting((0.9, 0.999), help="the moment decays")
    warmup_steps: int = setting(2000, help="linear warm-up steps (fewer when the run is shorter)")
    min_lr_ratio: float = setting(0.01, help="the cosine decays to lr x this")
    grad_clip: float | None = setting(None, help="clip the gradient norm to this; null: never")


@dataclass
class AugmentConfig:
    """RVT-2's SE(3) augmentation of cloud and target, drawn per sample (stage 1) or per window (stage 2)."""

    enabled: bool = setting(True, help="augment at all")
    trans_range: float = setting(0.125, help="translation, x (scene bounds size) per axis: +-12.5 cm for the 1 m "
                                             "cube")
    yaw_range_deg: float = setting(45.0, help="rotation about the vertical, +- degrees")
    per_window: bool = setting(True, help="stage 2: one draw for all steps of a window (false: a draw per step)")


@dataclass
class RunConfig:
    dir: str = setting("runs/stage1", help="the run's folder: config.yaml, checkpoints/, metrics.jsonl, "
                                           "tensorboard/")
    steps: int = setting(1000, help="optimizer steps in all (a resumed run may raise it)")
    seed: int = setting(0, help="initial weights, sampling and augmentation")
    log_every: int = setting(10, help="metrics.jsonl and tensorboard scalars every N steps")
    image_every: int = setting(200, help="tensorboard heatmap images every N steps; 0: never")
    checkpoint_every: int = setting(200, help="checkpoints/step_<n>.pt and last.pt every N steps and at the end")
    eval_every: int = setting(0, help="open-loop metrics (eval.open_loop) on data.eval_demos every N steps and at "
                                      "the last; 0: never")
    device: str = setting("auto", help="auto (cuda, the rank's local GPU, when available, else cpu), cpu or cuda")


EVAL_KEYS = ("run.eval_every", "data.eval_demos", "data.eval_episodes")
"""Settings of the open-loop metrics: they never change training, so a run resumes with other values."""


def check_positive(**values: int) -> None:
    for name, value in values.items():
        if value < 1:
            raise InputError(f"{name} must be >= 1, got {value}")


def load_train_config(cls: type, path: str, overrides: list[str]) -> Any:
    """A trainer YAML (``configs/train/*.yaml``) with ``key.sub=value`` overrides -> ``cls``.

    ``model`` names the network's YAML; an override ``model.<key>=value`` (e.g. ``model.mvt.depth_joint=1``) is a
    setting of that network and joins ``model_overrides``, which the stage applies when it loads the model YAML."""
    model = [item.removeprefix("model.") for item in overrides if item.startswith("model.")]
    data = apply_overrides(load_yaml(path), [item for item in overrides if not item.startswith("model.")])
    if model:
        data["model_overrides"] = [*(data.get("model_overrides") or []), *model]
    return from_dict(cls, data, Path(path).stem)


def config_yaml(config: Any) -> str:
    import yaml

    return yaml.safe_dump(json.loads(json.dumps(to_dict(config))), sort_keys=False)  # json: tuples -> lists


def compare_configs(saved: dict, current: Any, ignore: tuple[str, ...] = ("run.steps", *EVAL_KEYS)) -> list[str]:
    """Differences between a checkpoint's config and this run's (resume guard): ``"key.sub: old -> new"``."""
    return config_differences(saved, to_dict(current), ignore)


def config_differences(a: dict, b: dict, ignore: tuple[str, ...] = ()) -> list[str]:
    """``"key.sub: a -> b"`` for every leaf that differs between two nested config dicts (tuples equal lists)."""
    diffs: list[str] = []

    def walk(a: Any, b: Any, prefix: str) -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                walk(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else k)
        elif prefix not in ignore and _normal(a) != _normal(b):
            diffs.append(f"{prefix}: {a!r} -> {b!r}")

    walk(a, b, "")
    return diffs


def _normal(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def check_train_config(config: Any) -> None:
    """Input checks of a stage config before anything is built: the output folders, and that every task of
    ``data.tasks`` is known and has committed episodes under ``data.demos``. Raises :class:`InputError`."""
    data, run = config.data, config.run
    check_output_dir(run.dir, "run.dir")
    check_output_dir(data.replay, "data.replay")
    check_positive(**{"data.starts_every": data.starts_every})
    if data.episodes_per_task is not None:
        check_positive(**{"data.episodes_per_task": data.episodes_per_task})
    if not data.tasks:
        raise InputError("data.tasks is empty; name at least one task, e.g. ReopenDrawer-v1")
    if run.device not in DEVICES:
        raise InputError(f"run.device must be auto, cpu or cuda, got {run.device!r}")
    for task in data.tasks:
        episodes = Path(data.demos) / task / "episodes"
        if episodes.is_dir() and any(p.suffixes == [".json"] for p in episodes.glob("seed_*.json")):
            continue
        if task not in DEMONSTRATOR_TASKS:  # the ids alone: training on existing demos needs no ManiSkill
            raise InputError(f"data.tasks: unknown task {task!r}; known tasks (those with a demonstrator): "
                             f"{list(DEMONSTRATOR_TASKS)}")
        raise MissingInputError(f"data.demos={data.demos!r} holds no episodes of {task} (no {episodes}/seed_*.json); "
                                f"generate them with `python -m tasks.generate tasks={task} out={data.demos}`")


def check_eval_config(config: Any) -> None:
    """Input checks of the open-loop metric settings (``run.eval_every``, ``data.eval_demos``,
    ``data.eval_episodes``): raises :class:`InputError` / :class:`MissingInputError`; nothing is loaded."""
    run, data = config.run, config.data
    if run.eval_every < 0:
        raise InputError(f"run.eval_every must be >= 0 (0: never), got {run.eval_every}")
    if not run.eval_every:
        return
    if not data.eval_demos:
        raise InputError(f"run.eval_every={run.eval_every} needs data.eval_demos, a demos root of validation episodes "
                         f"of the same tasks (python -m tasks.generate tasks=<id> seed_start={VALIDATION_SEED_START} "
                         "out=data/demos_val)")
    if data.eval_episodes is not None:
        check_positive(**{"data.eval_episodes": data.eval_episodes})
    for task in data.tasks:
        episodes = Path(data.eval_demos) / task / "episodes"
        if not (episodes.is_dir() and any(episodes.glob("seed_*.json"))):
            raise MissingInputError(f"data.eval_demos={data.eval_demos!r} holds no episodes of {task} (no {episodes}/"
                                    f"seed_*.json); generate them with `python -m tasks.generate tasks={task} "
                                    f"seed_start={VALIDATION_SEED_START} out={data.eval_demos}`")


@dataclass
class Stage1Config:
    """``python -m trainer.stage1``: SAM2Act on single keyframe transitions."""

    model: str = setting("configs/model/sam2act_cpu.yaml", help="the network's YAML (configs/model/); "
                                                                "model.<key>=value sets one of its keys")
    model_overrides: list[str] = setting(factory=list, help="the network's key=value settings over its YAML")
    batch_size: int = setting(8, help="global batch: split evenly across the processes")
    data: DataConfig = field(default_factory=DataConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    run: RunConfig = field(default_factory=RunConfig)


def _stage2_optim() -> OptimConfig:
    return OptimConfig(lr_per_sample=1.25e-6)  # SAM2Act+: 1.25e-6 x the samples (windows x window) per step


@dataclass
class Stage2Config:
    """``python -m trainer.stage2``: SAM2Act+'s memory on windows of consecutive keyframes."""

    model: str = setting("configs/model/sam2act_plus_cpu.yaml", help="SAM2Act+'s YAML; its SAM2Act part must "
                                                                     "equal the stage-1 network's")
    model_overrides: list[str] = setting(factory=list, help="the network's key=value settings over its YAML")
    init: str = setting("runs/stage1/checkpoints/last.pt", help="the stage-1 checkpoint to start from")
    windows: int = setting(1, help="global windows per step, split across the processes (the paper: one per GPU)")
    window: int | None = setting(None, help="keyframes per window; null: memory.window_per_task (the smallest "
                                            "over data.tasks)")
    data: DataConfig = field(default_factory=DataConfig)
    optim: OptimConfig = field(default_factory=_stage2_optim)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    run: RunConfig = field(default_factory=lambda: RunConfig(dir="runs/stage2"))

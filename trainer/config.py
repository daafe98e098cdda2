"""The settings both stages share (data, optimizer, run), the YAML loader of a stage config, and the input checks
made before anything is built."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from sam2act_ms.data.seeds import VALIDATION_SEED_START
from sam2act_ms.data.task_ids import DEMONSTRATOR_TASKS, MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import InputError, MissingInputError, check_output_dir
from sam2act_ms.utils.config import apply_overrides, from_dict, load_yaml, to_dict
from sam2act_ms.utils.device import DEVICES


@dataclass
class DataConfig:
    demos: str = "data/demos"  # tasks.generate's --out: <demos>/<task>/episodes
    tasks: list[str] = field(default_factory=lambda: list(MEMORYBENCH_TASKS))
    replay: str = "data/replay"  # where the memory-mapped keyframe replay is built (once, by rank 0)
    episodes_per_task: int | None = None  # the first N successful episodes per task, by seed; None: all
    starts_every: int = 10  # dense start frames (a multiple of the demos' --obs-every)
    chain_fraction: float | None = 0.75  # stage 1: share of keyframe-chain states per task; None: as stored
    task_uniform: bool = True  # stage 1: every task drawn equally often
    eval_demos: str | None = None  # validation demos root (<root>/<task>/episodes) for run.eval_every's metrics
    eval_episodes: int | None = None  # the first N of them per task; None: all


@dataclass
class OptimConfig:
    """LAMB (the paper's optimizer, timm's pure-PyTorch implementation) or AdamW, with RVT-2's linear warm-up +
    cosine schedule."""

    name: str = "lamb"  # lamb | adamw
    lr_per_sample: float = 1.25e-5  # lr = lr_per_sample x global batch size, as RVT-2 / SAM2Act scale it
    weight_decay: float = 1e-4
    betas: tuple[float, float] = (0.9, 0.999)
    warmup_steps: int = 2000
    min_lr_ratio: float = 0.01  # cosine decays to lr x this
    grad_clip: float | None = None


@dataclass
class AugmentConfig:
    """RVT-2's SE(3) augmentation of cloud and target, drawn per sample (stage 1) or per window (stage 2)."""

    enabled: bool = True
    trans_range: float = 0.125  # x (scene bounds size) per axis: +-12.5 cm for the 1 m cube
    yaw_range_deg: float = 45.0
    per_window: bool = True  # stage 2: one draw for all steps of a window (False: a draw per step)


@dataclass
class RunConfig:
    dir: str = "runs/stage1"
    steps: int = 1000
    seed: int = 0
    log_every: int = 10
    image_every: int = 200  # tensorboard heatmap images; 0: never
    checkpoint_every: int = 200
    eval_every: int = 0  # open-loop metrics (eval.open_loop) on data.eval_demos every N steps and at the last; 0: never
    device: str = "auto"  # auto: cuda (the rank's local GPU) when available, else cpu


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


def config_keys_help(config_cls: type) -> str:
    """Every key of a stage config with its dataclass default, one per line (for ``--help``)."""
    import yaml

    def walk(node: Any, prefix: str) -> Iterator[str]:
        for key, value in node.items():
            if isinstance(value, dict) and value:
                yield from walk(value, f"{prefix}{key}.")
            else:
                flow = yaml.safe_dump(json.loads(json.dumps(value)), default_flow_style=True, width=10_000)
                yield f"  {prefix}{key}={flow.strip().removesuffix('...').strip()}"

    return "\n".join(walk(to_dict(config_cls()), ""))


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
                                f"generate them with `python -m tasks.generate --task {task} --out {data.demos}`")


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
                         f"of the same tasks (python -m tasks.generate --seed-start {VALIDATION_SEED_START} "
                         "--out data/demos_val)")
    if data.eval_episodes is not None:
        check_positive(**{"data.eval_episodes": data.eval_episodes})
    for task in data.tasks:
        episodes = Path(data.eval_demos) / task / "episodes"
        if not (episodes.is_dir() and any(episodes.glob("seed_*.json"))):
            raise MissingInputError(f"data.eval_demos={data.eval_demos!r} holds no episodes of {task} (no {episodes}/"
                                    f"seed_*.json); generate them with `python -m tasks.generate --task {task} "
                                    f"--seed-start {VALIDATION_SEED_START} --out {data.eval_demos}`")

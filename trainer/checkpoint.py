"""Writing checkpoints and resuming from them: model, optimizer, schedule and every rank's RNG, written atomically
by rank 0; a resumed run is bit-identical to an uninterrupted one. A damaged ``last.pt`` (truncated, zeroed,
overwritten: see :func:`read_intact`) is never trained on: the run resumes from the newest intact ``step_<n>.pt``
and says so, or, when none is intact, is refused, its files left as they are. Reading a checkpoint back as a policy
is the policies' own job (``sam2act_ms.models.checkpoint``)."""
from __future__ import annotations

import logging
import re
import shutil
import time
from pathlib import Path
from typing import Any

import torch
from torch import nn
from torch.optim.lr_scheduler import LRScheduler

from sam2act_ms.data.replay import demonstrator_versions
from sam2act_ms.models.checkpoint import CHECKPOINT_FORMAT_VERSION, load_checkpoint
from sam2act_ms.utils.cli import InputError, one_line
from sam2act_ms.utils.config import to_dict
from sam2act_ms.utils.io import atomic_path
from sam2act_ms.utils.provenance import code_state
from trainer.config import compare_configs
from trainer.distributed import Dist, all_ranks, rank_generators
from trainer.optim import restore_optimizer

log = logging.getLogger(__name__)

CHECKPOINT_DIR = "checkpoints"
LAST = "last.pt"
RESUME_KEYS = ("stage", "step", "config", "model", "optimizer", "scheduler", "rng")  # what resume() reads
_STEP_FILE = re.compile(r"step_(\d+)\.pt")


def checkpoint_path(run_dir: str | Path, step: int | None = None) -> Path:
    name = LAST if step is None else f"step_{step:07d}.pt"
    return Path(run_dir) / CHECKPOINT_DIR / name


def step_checkpoints(run_dir: str | Path) -> list[Path]:
    """The run's ``step_<n>.pt`` files, the newest (highest ``n``) first (an unfinished atomic write,
    ``.step_<n>.pt.*.tmp``, is not one)."""
    found = [(int(m[1]), p) for p in (Path(run_dir) / CHECKPOINT_DIR).glob("step_*.pt")
             if (m := _STEP_FILE.fullmatch(p.name))]
    return [p for _, p in sorted(found, reverse=True)]


def read_intact(path: str | Path) -> dict:
    """The checkpoint record at ``path`` if it is intact, else :class:`InputError` saying what is wrong: intact is
    what ``load_checkpoint`` reads (a complete archive, every record matching its CRC-32, weights only) and holds
    every key of ``RESUME_KEYS``."""
    state = load_checkpoint(path)
    missing = sorted(set(RESUME_KEYS) - set(state))
    if missing:
        raise InputError(f"{path} lacks what a resume needs (missing {missing})")
    return state


def _resume_point(run_dir: str | Path) -> tuple[Path, dict, list[str]] | None:
    """The checkpoint to resume ``run_dir`` from: ``last.pt``, else the newest intact ``step_<n>.pt`` -> (its path,
    its record, why each newer one was passed over), or None when the run has no checkpoint file at all;
    :class:`InputError` (naming every file and how to go on) when none is intact."""
    last = checkpoint_path(run_dir)
    candidates = ([last] if last.exists() else []) + step_checkpoints(run_dir)
    if not candidates:
        return None
    passed_over = [] if last.exists() else [f"{last} is missing"]
    for path in candidates:
        try:
            return path, read_intact(path), passed_over
        except InputError as e:
            passed_over.append(one_line(e))
    raise InputError(f"cannot resume run.dir={str(run_dir)!r}: no intact checkpoint ({'; '.join(passed_over)}); "
                     f"nothing was changed: delete {run_dir} to start over, or pass another run.dir")


def replay_info(replay) -> dict:
    """What a policy trained on ``replay`` expects of its observations, and which demonstrators made its demos
    (stored in its checkpoints)."""
    rgb = replay.transitions["obs", "sensor_data", replay.cameras[0], "rgb"]
    return {"cameras": replay.cameras, "image_size": int(rgb.shape[1]), "tasks": replay.env_ids,
            "instructions": replay.instructions, "replay_digest": replay.record["digest"],
            "demonstrator_versions": demonstrator_versions(replay.record)}


def capture_rng(generators: dict[str, torch.Generator]) -> dict:
    """This rank's random state: torch's global CPU RNG (dropout, fine-view noise), CUDA's, and named generators."""
    state = {"torch": torch.get_rng_state(), "generators": {k: g.get_state() for k, g in generators.items()}}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng(state: dict, generators: dict[str, torch.Generator]) -> None:
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])
    for name, g in generators.items():
        g.set_state(state["generators"][name])


def save_checkpoint(stage: str, step: int, config: Any, model_config: Any, model: nn.Module,
                    optimizer: torch.optim.Optimizer, scheduler: LRScheduler,
                    generators: dict[str, torch.Generator], replay, ctx: Dist, train_seconds: float) -> None:
    """Called on every rank (it gathers every rank's RNG); rank 0 atomically writes ``last.pt`` and, every
    ``run.checkpoint_every`` steps, ``step_<n>.pt`` (before it, with the same bytes): everything a resume needs,
    what the evaluator must reproduce (cameras, image size, tasks, instructions), the code it was trained with
    (``code``: commit, dirty), and ``train_seconds``, the wall time of the steps so far over every run that led here
    (a resumed run's summary reports the whole)."""
    rng = all_ranks(capture_rng(generators), ctx)
    if not ctx.is_main:
        return
    run_dir = config.run.dir
    state = {
        "format_version": CHECKPOINT_FORMAT_VERSION, "stage": stage, "step": step, "config": to_dict(config), "model_config": to_dict(model_config),
        "data": replay_info(replay),
        "model": model.state_dict(), "optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
        "rng": rng, "saved_at": time.time(), "train_seconds": train_seconds, "code": code_state(),
    }
    last = checkpoint_path(run_dir)
    # The step file first, then last.pt as a copy of it (the same bytes): killed in between, the run resumes from
    # the previous last.pt (or, without one, from this step file) and writes both again: no step_<n>.pt is lost.
    first = checkpoint_path(run_dir, step) if step % config.run.checkpoint_every == 0 else last
    with atomic_path(first) as tmp:
        torch.save(state, tmp)
    if first != last:
        with atomic_path(last) as tmp:
            shutil.copyfile(first, tmp)


def resume(stage: str, config: Any, model: nn.Module, optimizer: torch.optim.Optimizer, scheduler: LRScheduler,
           generators: dict[str, torch.Generator], replay, ctx: Dist) -> tuple[int, float]:
    """Load ``<run.dir>/checkpoints/last.pt`` when there is one (checked against this run's config and demos) ->
    the step to start from and the wall seconds the steps before it took ((0, 0.0) without any checkpoint).

    A missing or damaged ``last.pt`` (:func:`read_intact`) is passed over for the newest intact ``step_<n>.pt``:
    a warning names the damaged files and the one resumed from, and rank 0 copies that one onto ``last.pt``
    (atomically; the next save would replace it anyway, and a run with no step left would keep a damaged
    ``last.pt`` for good). With no intact checkpoint the run is refused (:class:`InputError`) and nothing is
    written."""
    run = config.run
    found = _resume_point(run.dir)
    if found is None:
        return 0, 0.0
    path, state, passed_over = found
    if state["stage"] != stage:
        raise InputError(f"{path} is a {state['stage']} checkpoint; run.dir={run.dir!r} cannot resume {stage}")
    diffs = compare_configs(state["config"], config)
    if diffs:
        raise InputError(f"{path} was written with another config; use a new run.dir or the same settings. "
                         f"Differences: {'; '.join(diffs)}")
    if state["step"] > run.steps:
        raise InputError(f"{path} is at step {state['step']}, beyond run.steps={run.steps}")
    saved_digest = state.get("data", {}).get("replay_digest")
    if saved_digest != replay.record["digest"]:
        raise InputError(f"{path} was trained on other demos than {replay.path} now holds (replay digest "
                         f"{saved_digest} -> {replay.record['digest']}); use a new run.dir")
    model.load_state_dict(state["model"])
    restore_optimizer(optimizer, scheduler, state["optimizer"], state["scheduler"])
    if len(state["rng"]) == ctx.world_size:
        restore_rng(state["rng"][ctx.rank], generators)
    else:
        log.warning("checkpoint holds the RNG of %d processes, this run has %d: reseeding from step %d",
                    len(state["rng"]), ctx.world_size, state["step"])
        for name, g in rank_generators(run.seed, ctx.rank, state["step"]).items():
            generators[name].set_state(g.get_state())
        torch.manual_seed(run.seed + ctx.rank + 104_729 * state["step"])
    if passed_over and ctx.is_main:
        log.warning("%s; resuming from %s (step %d), copied onto %s", "; ".join(passed_over), path, state["step"],
                    LAST)
        with atomic_path(checkpoint_path(run.dir)) as tmp:
            shutil.copyfile(path, tmp)
    log.info("resuming %s at step %d", run.dir, state["step"])
    return state["step"], float(state.get("train_seconds", 0.0))

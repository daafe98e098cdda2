"""Writing checkpoints and resuming from them: model, optimizer, schedule and every rank's RNG, written atomically
by rank 0; a resumed run is bit-identical to an uninterrupted one. Reading a checkpoint back as a policy is the
policies' own job (``sam2act_ms.models.checkpoint``)."""
from __future__ import annotations

import logging
import shutil
import time
from pathlib import Path
from typing import Any

import torch
from torch import nn
from torch.optim.lr_scheduler import LRScheduler

from sam2act_ms.data.replay import demonstrator_versions
from sam2act_ms.models.checkpoint import load_checkpoint
from sam2act_ms.utils.cli import InputError
from sam2act_ms.utils.config import to_dict
from sam2act_ms.utils.io import atomic_path
from sam2act_ms.utils.provenance import code_state
from trainer.config import compare_configs
from trainer.distributed import Dist, all_ranks, rank_generators
from trainer.optim import restore_optimizer

log = logging.getLogger(__name__)

CHECKPOINT_DIR = "checkpoints"
LAST = "last.pt"


def checkpoint_path(run_dir: str | Path, step: int | None = None) -> Path:
    name = LAST if step is None else f"step_{step:07d}.pt"
    return Path(run_dir) / CHECKPOINT_DIR / name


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
    ``run.checkpoint_every`` steps, a ``step_<n>.pt`` copy: everything a resume needs, what the evaluator must
    reproduce (cameras, image size, tasks, instructions), the code it was trained with (``code``: commit, dirty),
    and ``train_seconds``, the wall time of the steps so far over every run that led here (a resumed run's summary
    reports the whole)."""
    rng = all_ranks(capture_rng(generators), ctx)
    if not ctx.is_main:
        return
    run_dir = config.run.dir
    state = {
        "stage": stage, "step": step, "config": to_dict(config), "model_config": to_dict(model_config),
        "data": replay_info(replay),
        "model": model.state_dict(), "optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
        "rng": rng, "saved_at": time.time(), "train_seconds": train_seconds, "code": code_state(),
    }
    last = checkpoint_path(run_dir)
    with atomic_path(last) as tmp:
        torch.save(state, tmp)
    if step % config.run.checkpoint_every == 0:  # the same bytes: copy instead of serializing a second time
        with atomic_path(checkpoint_path(run_dir, step)) as tmp:
            shutil.copyfile(last, tmp)


def resume(stage: str, config: Any, model: nn.Module, optimizer: torch.optim.Optimizer, scheduler: LRScheduler,
           generators: dict[str, torch.Generator], replay, ctx: Dist) -> tuple[int, float]:
    """Load ``<run.dir>/checkpoints/last.pt`` when there is one (checked against this run's config and demos) ->
    the step to start from and the wall seconds the steps before it took ((0, 0.0) without one)."""
    run = config.run
    path = checkpoint_path(run.dir)
    if not path.exists():
        return 0, 0.0
    state = load_checkpoint(path)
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
    log.info("resuming %s at step %d", run.dir, state["step"])
    return state["step"], float(state.get("train_seconds", 0.0))

"""The open-loop metrics (``eval.open_loop``) a run computes on held-out demos every ``run.eval_every`` steps."""
from __future__ import annotations

import logging
from typing import Any, Callable

import torch
from torch import nn

from sam2act_ms.models.policy import eval_mode
from trainer.config import check_eval_config
from trainer.distributed import Dist

log = logging.getLogger(__name__)


def offline_evaluator(policy: nn.Module, cameras: list[str], config: Any, ctx: Dist
                      ) -> Callable[[int], dict[str, float]] | None:
    """Rank 0's open-loop metrics of ``policy`` (the SAM2ActPolicy in stage 1, the SAM2ActPlus in stage 2) on the
    held-out episodes of ``data.eval_demos`` for ``data.tasks``, as ``<task>/<metric>`` scalars; None when
    ``run.eval_every`` is 0 (and on the other ranks).

    The episodes are loaded once, here. Each evaluation runs in ``eval_mode`` under ``torch.no_grad()`` and
    ``torch.random.fork_rng`` (the global CPU RNG and every CUDA device's are put back after), then resets the
    policy's episode state, so a run trains the same with or without it, and resumes bit-identically."""
    check_eval_config(config)
    run, data = config.run, config.data
    if not run.eval_every or not ctx.is_main:
        return None
    from eval.held_out_demos import load_eval_episodes
    from eval.open_loop import offline_metrics, scalar_metrics

    episodes = load_eval_episodes(data.eval_demos, data.tasks, data.eval_episodes, cameras)
    log.info("open-loop metrics every %d steps on %d held-out episodes of %s", run.eval_every, len(episodes),
             data.eval_demos)

    def evaluate(step: int) -> dict[str, float]:
        with torch.random.fork_rng(devices=range(torch.cuda.device_count())):
            try:
                with eval_mode(policy), torch.no_grad():
                    result = offline_metrics(policy, episodes)
            finally:
                policy.reset()
        scalars = scalar_metrics(result)
        log.info("step %d open-loop: %s", step, ", ".join(f"{k} {v:.3g}" for k, v in scalars.items()
                                                           if k.endswith(("fine_cm_median", "memory_decision"))))
        return scalars

    return evaluate


def due(step: int, every: int, last: int) -> bool:
    """Whether something run every ``every`` steps (0: never) is due after step ``step`` (and at the ``last``)."""
    return bool(every) and (step % every == 0 or step == last)

"""One task's run of ``tasks.generate``: check it, plan what is left (:mod:`tasks.generation.resume`), generate it
in this process or in workers (:mod:`tasks.generation.pool`), and write the summary
(:mod:`tasks.generation.summary`)."""
from __future__ import annotations

import time
from typing import Any

from tqdm import tqdm

from sam2act_ms.utils.io import write_json_atomic
from tasks.generation.config import GenerateConfig
from tasks.generation.episode import EpisodeGenerator
from tasks.generation.pool import run_in_workers
from tasks.generation.resume import seeds_to_generate
from tasks.generation.summary import summarize
from tasks.solvers.registry import check_task

EPISODE_FIELDS = ("task", "out", "obs_every", "image_size", "variation", "mcap", "perturbation")
"""GenerateConfig fields that shape an episode (the others only choose which seeds run, and how)."""


def generate(config: GenerateConfig, generator: EpisodeGenerator | None = None) -> dict[str, Any]:
    """Generate (or complete) the episodes of ``config``; writes (``config.summary_path()``) and returns the summary.

    ``generator``: an EpisodeGenerator of the same config whose envs are already built, reused by
    single-process runs (``workers == 1``) that call ``generate`` more than once.
    """
    config.validate()
    check_task(config.task, config.variation)
    if generator is not None:
        differ = [f for f in EPISODE_FIELDS if getattr(generator.config, f) != getattr(config, f)]
        if differ:
            raise ValueError(f"generator was built with other {differ} than this config")
    start = time.perf_counter()
    todo, counts = seeds_to_generate(config)
    total = len(config.seeds())
    bar = tqdm(total=total, initial=total - len(todo), desc=config.task, unit="demo")
    succeeded_now = 0
    if not todo:
        rows = iter(())
    elif config.workers == 1:
        generator = generator or EpisodeGenerator(config)
        rows = map(generator.run, todo)
    else:
        rows = run_in_workers(config, todo)
    for row in rows:
        succeeded_now += row["status"] == "succeeded"
        bar.update(1)
        bar.set_postfix(ok=succeeded_now, failed=bar.n - bar.initial - succeeded_now)
    bar.close()
    summary = summarize(config)
    summary.update(
        generated_now=len(todo),
        **counts,
        seconds=round(time.perf_counter() - start, 2),
        workers=config.workers,
        obs_every=config.obs_every,
        image_size=config.image_size,
        forced_variation=config.variation,
        perturbation=list(config.perturbation) if config.perturbation else None,
    )
    write_json_atomic(config.summary_path(), summary)
    return summary

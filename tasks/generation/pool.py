"""The seeds of one task run in ``config.workers`` spawned processes, each with its own
:class:`~tasks.generation.episode.EpisodeGenerator` (envs built once per process, one torch thread each)."""
from __future__ import annotations

import multiprocessing
from typing import Any, Iterator

from tasks.generation.config import GenerateConfig
from tasks.generation.episode import EpisodeGenerator

_WORKER: EpisodeGenerator | None = None
"""The generator of this worker process."""


def run_in_workers(config: GenerateConfig, seeds: list[int]) -> Iterator[dict[str, Any]]:
    """The summary row of each seed of ``seeds`` (in the order they finish), run in up to ``config.workers``
    processes."""
    context = multiprocessing.get_context("spawn")
    with context.Pool(min(config.workers, len(seeds)), initializer=_init_worker, initargs=(config,)) as pool:
        yield from pool.imap_unordered(_run_in_worker, seeds)


def _init_worker(config: GenerateConfig) -> None:
    import torch

    global _WORKER
    torch.set_num_threads(1)
    _WORKER = EpisodeGenerator(config)


def _run_in_worker(seed: int) -> dict[str, Any]:
    assert _WORKER is not None
    return _WORKER.run(seed)

"""One task's run of ``tasks.generate``: which seeds, what each episode holds, where it goes. Light (no ManiSkill),
so the command line checks it before it imports the simulator."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sam2act_ms.data.seeds import TEST_SEED_START, TRAIN_SEED_START
from sam2act_ms.utils.cli import InputError, at_least, shard_seeds


@dataclass
class GenerateConfig:
    task: str
    episodes: int = 100
    out: str = "data/demos"
    seed_start: int = TRAIN_SEED_START
    workers: int = 1
    mcap: bool = False
    obs_every: int = 10
    image_size: int | None = None
    """camera width = height in pixels; None keeps the task's default (128)."""
    variation: int | None = None
    """force this variation on every seed; None cycles them (``balanced_variation``: seed % variations)."""
    perturbation: tuple[str, ...] | None = None
    """Colosseum factor names applied to both the demo env and the camera env (None: unperturbed)."""
    retry_failed: bool = False
    shard: tuple[int, int] | None = None
    """(K, N): run only the seeds whose index from seed_start is K modulo N (``shard_seeds``); None: all."""

    def seeds(self) -> range:
        """The seeds this run generates and sums up: the requested range, or this shard's part of it."""
        return shard_seeds(self.seed_start, self.episodes, self.shard)

    @property
    def task_dir(self) -> Path:
        """``<out>/<task>``: the task's episodes (``episodes/``) and summaries."""
        return Path(self.out) / self.task

    def summary_path(self) -> Path:
        """``<out>/<task>/summary.json``, or ``summary_shard_K_of_N.json`` for a shard (never the whole range's)."""
        name = "summary.json" if self.shard is None else f"summary_shard_{self.shard[0]}_of_{self.shard[1]}.json"
        return self.task_dir / name

    def env_kwargs(self) -> dict[str, Any]:
        """gym.make keyword arguments shared by the demo env and the camera env."""
        return {} if self.perturbation is None else {"perturbation": list(self.perturbation)}

    def validate(self) -> None:
        """Raise :class:`InputError` (a ``ValueError``) naming the first value out of range."""
        for name in ("episodes", "workers", "obs_every"):
            at_least(name, getattr(self, name), 1)
        at_least("seed_start", self.seed_start, 0)
        at_least("image_size", self.image_size, 8)
        if self.shard is not None and not 0 <= self.shard[0] < self.shard[1]:
            raise InputError(f"shard must be (K, N) with 0 <= K < N, got {self.shard}")
        end = self.seed_start + self.episodes
        if self.seed_start < TEST_SEED_START < end:
            raise InputError(
                f"seeds {self.seed_start}..{end - 1} straddle TEST_SEED_START={TEST_SEED_START}: train seeds "
                f"must stay below it and test seeds start at it"
            )

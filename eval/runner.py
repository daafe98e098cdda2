"""Running the episodes of a closed-loop evaluation and committing each: in this process, or in worker processes
that each load the policy once (``workers``)."""
from __future__ import annotations

import contextlib
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import numpy as np

from eval.gallery import strip_picture, write_png
from eval.records import (RESULTS_FORMAT_VERSION, episode_record_path, episode_strip_path,
                          episode_video_path)
from sam2act_ms.utils.io import write_json_atomic

if TYPE_CHECKING:
    from eval.rollout import EpisodeResult, Rollout
    from eval.video import VideoOptions


def load_evaluated_policy(checkpoint: str, device: Any) -> tuple[Any, dict]:
    """The policy of ``checkpoint`` on ``device`` (or the random-pose baseline) and its info (``stage``, ``step``,
    ``data``, ...: ``sam2act_ms.models.checkpoint.checkpoint_info``)."""
    from eval import baselines
    from sam2act_ms.models.checkpoint import load_policy

    if checkpoint == baselines.NAME:
        return baselines.RandomPosePolicy(), {"stage": "baseline", "step": 0, "data": {}}
    return load_policy(checkpoint, device)


@dataclass(frozen=True)
class EpisodeSettings:
    """What every episode of one evaluation shares (each worker gets it once)."""

    out: Path  # <out>/<setting>
    checkpoint_id: dict  # eval.records.checkpoint_identity(), stored in every record
    image_size: int  # camera width = height, px: the size the policy was trained on
    perturbation: list[str] | None
    max_keyframes: int
    video: VideoOptions | None


@dataclass(frozen=True)
class EpisodeJob:
    """One episode to run and commit."""

    task: str
    seed: int
    strip: bool  # keep the front camera at every step: the episode's gallery strip (episode_strip_path)
    film: bool  # film it into episode_video_path
    committed: bool = False  # its record exists (it runs again for a missing video or strip: the same episode)


class EpisodeRunner:
    """Runs and commits episodes, in the main process (``workers=1``) or in each worker: the policy, loaded once,
    and the Rollout of the task at hand (built on first use, rebuilt when the task changes)."""

    def __init__(self, policy: Any, settings: EpisodeSettings):
        self.policy, self.settings = policy, settings
        self.rollout: Rollout | None = None

    def run(self, job: EpisodeJob) -> EpisodeResult:
        """Run the episode, write its strip and video, then commit its record (last: a record on disk is a finished
        episode with its pictures) -> its result."""
        import torch

        from eval.rollout import Rollout
        from eval.video import EpisodeVideo

        s = self.settings
        if self.rollout is None or self.rollout.env_id != job.task:
            self.close()
            self.rollout = Rollout(job.task, s.image_size, s.perturbation)
        frames: list[np.ndarray] | None = [] if job.strip else None
        torch.manual_seed(0)  # the global RNG as the episode's first step finds it, whoever ran what before it
        video_path = episode_video_path(s.out, job.task, job.seed)
        with EpisodeVideo(video_path, s.video) if job.film else contextlib.nullcontext() as episode_video:
            result = self.rollout.run(self.policy, job.seed, s.max_keyframes, frames, video=episode_video)
        if frames:
            write_png(episode_strip_path(s.out, job.task, job.seed),
                      strip_picture(frames, f"{job.task} seed {job.seed} variation {result.variation}: "
                                            f"{'success' if result.success else 'failure'}"))
        write_json_atomic(episode_record_path(s.out, job.task, job.seed),
                          {"format_version": RESULTS_FORMAT_VERSION, "checkpoint": s.checkpoint_id,
                           "result": asdict(result)})
        return result

    def close(self) -> None:
        if self.rollout is not None:
            self.rollout.close()
            self.rollout = None


_WORKER: EpisodeRunner | None = None


def _init_worker(checkpoint: str, device: str, settings: EpisodeSettings) -> None:
    global _WORKER
    import torch

    torch.set_num_threads(1)
    _WORKER = EpisodeRunner(load_evaluated_policy(checkpoint, device)[0], settings)


def _run_in_worker(job: EpisodeJob) -> EpisodeResult:
    assert _WORKER is not None
    return _WORKER.run(job)


def run_episodes(jobs: list[EpisodeJob], policy: Any, settings: EpisodeSettings, workers: int, checkpoint: str,
                 device: str) -> Iterator[tuple[EpisodeJob, EpisodeResult]]:
    """Run and commit ``jobs`` (``EpisodeRunner.run``) -> each job with its result: in order in this process with
    ``policy`` when one process is enough, else as they finish in ``workers`` spawned processes, each loading
    ``checkpoint`` on ``device`` once. A failed episode cancels the jobs not yet started; the running ones finish
    and commit."""
    processes = min(workers, len(jobs))
    if processes <= 1:
        runner = EpisodeRunner(policy, settings)
        try:
            for job in jobs:
                yield job, runner.run(job)
        finally:
            runner.close()
        return
    with ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker,
                             initargs=(checkpoint, device, settings)) as pool:
        futures = {pool.submit(_run_in_worker, job): job for job in jobs}
        try:
            for future in as_completed(futures):
                yield futures[future], future.result()
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise

"""The closed-loop evaluation ``python -m eval`` runs: which episodes a (re)run still needs, running them, and the
summary it writes (``<out>/<setting>/results.json``, ``results.md`` and the galleries, or a shard's summary)."""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from eval.gallery import GALLERY_EPISODES, write_gallery
from eval.records import (RESULTS_FORMAT_VERSION, checkpoint_identity, episode_record_path, episode_strip_path,
                          episode_video_path, load_done, setting_name, shard_results_path)
from eval.runner import EpisodeJob, EpisodeSettings, load_evaluated_policy, run_episodes
from eval.summary import markdown_table, summarize
from sam2act_ms.utils.cli import InputError, shard_seeds
from sam2act_ms.utils.io import write_bytes_atomic, write_json_atomic

if TYPE_CHECKING:
    from eval.rollout import EpisodeResult
    from eval.video import VideoOptions


def plan_task(settings: EpisodeSettings, task: str, seeds: range, seed_start: int
              ) -> tuple[dict[int, EpisodeResult], list[EpisodeJob]]:
    """The committed episodes of ``task`` among ``seeds`` (``{seed: result}``) and the jobs of the others. A
    committed episode runs again when it is among the first ``GALLERY_EPISODES`` and neither its strip nor the
    task's gallery exists, or among the first ``video.episodes`` and its video is missing (neither changes the
    episode). An episode among the first keeps its strip or is filmed whenever it runs, so they match its record."""
    out, video = settings.out, settings.video
    gallery = out / f"gallery_{task}.png"
    done: dict[int, EpisodeResult] = {}
    jobs: list[EpisodeJob] = []
    for seed in seeds:
        strip = seed - seed_start < GALLERY_EPISODES
        film = video is not None and seed - seed_start < video.episodes
        result = load_done(episode_record_path(out, task, seed), settings.checkpoint_id)
        strip_missing = strip and not episode_strip_path(out, task, seed).exists() and not gallery.exists()
        video_missing = film and not episode_video_path(out, task, seed).exists()
        if result is not None and not strip_missing and not video_missing:
            done[seed] = result
        else:
            jobs.append(EpisodeJob(task, seed, strip, film, committed=result is not None))
    return done, jobs


def evaluate(checkpoint: str, tasks: list[str] | None, episodes: int, seed_start: int, max_keyframes: int,
             perturbation: list[str] | None, out: str, device: str = "auto",
             video: VideoOptions | None = None, workers: int = 1, shard: tuple[int, int] | None = None) -> dict:
    """Run (or resume) the evaluation -> the results dict (also ``<out>/<setting>/results.json``); ``video``:
    film the first ``video.episodes`` episodes of each task (None: none). A committed episode runs again when its
    video or its strip of the task's gallery is missing (``plan_task``). ``workers``: processes running episodes
    (``eval.runner.run_episodes``). ``shard`` ``(K, N)``: only the seeds whose index is K modulo N, summed up in
    ``results_shard_K_of_N.json`` instead (no results.json, results.md or galleries)."""
    from sam2act_ms.utils.device import resolve_device
    from sam2act_ms.utils.provenance import code_state
    from tasks.perturbations.factors import SETTINGS

    if episodes < 1 or max_keyframes < 1 or workers < 1:
        raise ValueError(f"episodes, max_keyframes and workers must be >= 1, got {episodes}, {max_keyframes} and "
                         f"{workers}")
    if shard is not None and not 0 <= shard[0] < shard[1]:
        raise ValueError(f"shard must be (K, N) with 0 <= K < N, got {shard}")
    if perturbation:
        unknown = [p for p in perturbation if p not in SETTINGS]
        if unknown:
            raise ValueError(f"unknown perturbation(s) {unknown}; valid: {list(SETTINGS)}")
    torch_device = resolve_device(device)
    policy, info = load_evaluated_policy(checkpoint, torch_device)
    data = info["data"]
    tasks = tasks or data.get("tasks")
    if not tasks:
        raise InputError(f"{checkpoint} does not record its tasks; give tasks=...")
    setting = setting_name(perturbation)
    settings = EpisodeSettings(Path(out) / setting, checkpoint_identity(checkpoint, info),
                               int(data.get("image_size", 128)), perturbation, max_keyframes, video)
    seeds = shard_seeds(seed_start, episodes, shard)
    results: dict[str, dict[int, EpisodeResult]] = {}
    jobs: list[EpisodeJob] = []
    for task in tasks:
        results[task], todo = plan_task(settings, task, seeds, seed_start)
        jobs += todo
    bar = tqdm(total=len(tasks) * len(seeds), initial=len(tasks) * len(seeds) - len(jobs), desc=f"eval {setting}",
               unit="episode")
    for job, result in run_episodes(jobs, policy, settings, workers, checkpoint, str(torch_device)):
        results[job.task][job.seed] = result
        bar.update(1)
    bar.close()
    summaries: dict[str, dict] = {}
    all_rows: dict[str, list[dict]] = {}
    for task in tasks:
        ordered = [results[task][seed] for seed in seeds]
        if shard is None:
            write_gallery(settings.out, task, list(seeds[:GALLERY_EPISODES]),
                          stale=any(job.task == task and job.strip and not job.committed for job in jobs))
        summaries[task] = summarize(ordered)
        all_rows[task] = [{k: v for k, v in asdict(r).items() if k != "steps"} for r in ordered]  # traces: per seed
    report = {"format_version": RESULTS_FORMAT_VERSION, "checkpoint": settings.checkpoint_id,
              "setting": setting, "seed_start": seed_start,
              "max_keyframes": max_keyframes, "code": code_state(), "tasks": summaries, "episodes": all_rows}
    if shard is not None:
        report["shard"] = {"index": shard[0], "count": shard[1], "episodes": episodes}
        write_json_atomic(shard_results_path(settings.out, shard), report)
        return report
    write_json_atomic(settings.out / "results.json", report)
    write_bytes_atomic(settings.out / "results.md", markdown_table(setting, summaries).encode())
    return report

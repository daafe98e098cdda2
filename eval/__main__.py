"""Closed-loop evaluation of a trained SAM2Act / SAM2Act+ checkpoint (or its published weights) on its tasks.

    python -m eval --checkpoint runs/stage2/checkpoints/last.pt [--tasks ReopenDrawer-v1 ...] [--episodes 25]
                   [--seed-start 1000000] [--max-keyframes 25] [--perturbation light_color] [--out runs/eval]
                   [--workers 4] [--shard K/N]
                   [--no-video | --video-episodes 2 --video-every 5 --video-cameras front]
    python -m eval --checkpoint results/weights/ReopenDrawer-v1/sam2act_plus.safetensors --seed-start 2000000

Episodes use the test seeds (from 1,000,000; demos are generated from 0). Each finished episode is committed as
<out>/<setting>/<task>/seed_<seed>.json, so a rerun skips it when it came from the same checkpoint (the same
file content, by sha256, stage, step and save time: records copied from another machine count); its ``steps``
trace every policy step: the predicted position, quaternion, gripper and ignore-collision flags, the coarse
branch's point, whether the planner reached the pose, and the TCP pose the arm got to. Writes
<out>/<setting>/results.json and results.md (success per task and per variation) and gallery_<task>.png, the
front camera at every keyframe step of the first episodes of each task (one strip per episode, kept as
<task>/seed_<seed>.strip.png). The first ``--video-episodes`` episodes of each task also get a video,
<out>/<setting>/<task>/seed_<seed>.mp4 (H.264; ``eval.video``): the front camera (or all cameras tiled) at every
keyframe step and every ``--video-every`` control steps between them, with the step, the predicted target and the
subgoals burned in.

``--workers N`` runs the episodes in N processes, each with the policy loaded once and one thread; every worker
commits its own episodes, and the summary is the one a single process writes. ``--shard K/N`` runs only the seeds
whose index from --seed-start is K modulo N (K is 0-based: shard 0/2 and 1/2 are the two halves; one shard per
machine, e.g. a SLURM array task) and writes their records and results_shard_K_of_N.json, never results.json.
To merge shards, copy their --out folders into one and run the same command without --shard: it reruns no
committed episode and writes results.json, results.md and the galleries.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import logging
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from tqdm import tqdm

from sam2act_ms.data.seeds import TEST_SEED_START
from sam2act_ms.utils.cli import (InputError, check_input_file, check_output_dir, input_errors, make_parser,
                                  non_negative_int, positive_int, shard_seeds, shard_spec)
from sam2act_ms.utils.io import sha256_file, write_bytes_atomic, write_json_atomic

# torch, cv2, ManiSkill and the models are imported where they are used, after the command line is parsed, so
# that --help and bad arguments answer at once.

log = logging.getLogger("eval")
GALLERY_EPISODES = 2
VIDEO_EPISODES, VIDEO_EVERY = 2, 5  # defaults of --video-episodes and --video-every (eval.video.VideoOptions)


def setting_name(perturbation: list[str] | None) -> str:
    from tasks.perturbations.factors import NONE

    return "+".join(perturbation) if perturbation else NONE


def episode_record_path(out: Path, task: str, seed: int) -> Path:
    return out / task / f"seed_{seed:07d}.json"


def episode_video_path(out: Path, task: str, seed: int) -> Path:
    return out / task / f"seed_{seed:07d}.mp4"


def episode_strip_path(out: Path, task: str, seed: int) -> Path:
    """The episode's strip of the task's gallery (``strip_picture``), written by whichever process ran it."""
    return out / task / f"seed_{seed:07d}.strip.png"


def shard_results_path(out: Path, shard: tuple[int, int]) -> Path:
    return out / f"results_shard_{shard[0]}_of_{shard[1]}.json"


def checkpoint_identity(checkpoint: str, info: dict) -> dict:
    """What a committed episode names its policy by (``load_done`` reuses only a record of the same one): the sha256
    of the checkpoint file with its stage, step and save time, so a record copied from another machine or folder
    counts; ``path`` ``"random"`` for the random-pose baseline."""
    from eval import baselines

    identity = {"stage": info["stage"], "step": info["step"], "saved_at": info.get("saved_at")}
    if checkpoint == baselines.NAME:
        return {"path": baselines.NAME, **identity}
    return {"sha256": sha256_file(checkpoint), **identity}


def load_evaluated_policy(checkpoint: str, device: Any) -> tuple[Any, dict]:
    """The policy of ``checkpoint`` on ``device`` (or the random-pose baseline) and its info (``stage``, ``step``,
    ``data``, ...: ``sam2act_ms.models.checkpoint.checkpoint_info``)."""
    from eval import baselines
    from sam2act_ms.models.checkpoint import load_policy

    if checkpoint == baselines.NAME:
        return baselines.RandomPosePolicy(), {"stage": "baseline", "step": 0, "data": {}}
    return load_policy(checkpoint, device)


def load_done(path: Path, checkpoint_id: dict) -> EpisodeResult | None:
    """A committed episode of the same checkpoint, else None (then it is run again)."""
    from eval.rollout import EpisodeResult

    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
        if record["checkpoint"] == checkpoint_id:
            return EpisodeResult(**record["result"])
    except (ValueError, KeyError, TypeError):
        log.warning("%s is unreadable: running the episode again", path)
    return None


def strip_picture(frames: list[np.ndarray], label: str, per_row: int = 13) -> np.ndarray:
    """Front-camera images of one episode in rows of ``per_row``, each numbered with its keyframe step."""
    import cv2

    panels = []
    for i, frame in enumerate(frames):
        image = np.ascontiguousarray(frame[..., :3]).copy()
        cv2.putText(image, str(i), (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1, cv2.LINE_AA)
        panels.append(image)
    from sam2act_ms.utils.image import tile

    strip = tile(panels, columns=min(per_row, len(panels)), fill=0)
    header = np.zeros((16, strip.shape[1], 3), np.uint8)
    cv2.putText(header, label, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([header, strip], axis=0)


def write_png(path: Path, rgb: np.ndarray) -> None:
    from sam2act_ms.utils.image import encode_png

    write_bytes_atomic(path, encode_png(rgb))


def read_png(path: Path) -> np.ndarray:
    """-> (H, W, 3) uint8 RGB."""
    import cv2

    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"{path} is not a readable PNG")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def write_gallery(out: Path, task: str, seeds: list[int], stale: bool) -> None:
    """``<out>/gallery_<task>.png``: the strips of the episodes ``seeds`` one below another, written when it is
    missing or ``stale`` (one of them ran again) and every strip is there (a folder from before the strips were
    kept has its gallery and keeps it)."""
    gallery = out / f"gallery_{task}.png"
    paths = [episode_strip_path(out, task, seed) for seed in seeds]
    if (gallery.exists() and not stale) or not paths or not all(p.exists() for p in paths):
        return
    strips = [read_png(p) for p in paths]
    width = max(s.shape[1] for s in strips)
    padded = [np.pad(s, ((0, 0), (0, width - s.shape[1]), (0, 0))) for s in strips]
    write_png(gallery, np.concatenate(padded, axis=0))


def summarize(results: list[EpisodeResult]) -> dict:
    by_variation: dict[int, list[bool]] = {}
    for r in results:
        by_variation.setdefault(r.variation, []).append(r.success)
    n = len(results)
    return {
        "episodes": n, "successes": sum(r.success for r in results),
        "success_rate": round(sum(r.success for r in results) / n, 4) if n else None,
        "keyframes_mean": round(float(np.mean([r.keyframes for r in results])), 2) if n else None,
        "planning_failures": sum(r.planning_failures for r in results),
        "per_variation": {str(v): round(sum(s) / len(s), 4) for v, s in sorted(by_variation.items())},
        "closed_loop_decision": decision_summary(results),
    }


def decision_summary(results: list[EpisodeResult]) -> dict | None:
    """MemoryBench: how the episodes' first post-cue decisions went (``eval.rollout.closed_loop_decision``):
    counts of right / wrong / never reached and ``accuracy`` = right / (right + wrong), whose chance level is
    1 / variations. None for tasks without memory decisions."""
    outcomes = [r.closed_loop_decision["outcome"] for r in results if r.closed_loop_decision is not None]
    if not outcomes:
        return None
    right, wrong = outcomes.count("right"), outcomes.count("wrong")
    return {"right": right, "wrong": wrong, "never_reached": outcomes.count("never reached"),
            "accuracy": round(right / (right + wrong), 4) if right + wrong else None}


def markdown_table(setting: str, summaries: dict[str, dict]) -> str:
    lines = [f"Setting `{setting}`", "", "| task | episodes | success rate | per variation | mean keyframes | "
             "planning failures | decision right / wrong / never reached |", "|---|---|---|---|---|---|---|"]
    for task, s in summaries.items():
        per = ", ".join(f"{v}: {rate:.2f}" for v, rate in s["per_variation"].items())
        d = s.get("closed_loop_decision")
        decision = "–" if d is None else f"{d['right']} / {d['wrong']} / {d['never_reached']}"
        rate = "–" if s["success_rate"] is None else f"{s['success_rate']:.2f}"  # None: a shard without seeds
        lines.append(f"| {task} | {s['episodes']} | {rate} | {per} | {s['keyframes_mean']} | "
                     f"{s['planning_failures']} | {decision} |")
    rates = [s["success_rate"] for s in summaries.values() if s["success_rate"] is not None]
    if rates:
        lines.append(f"| **mean** | | **{np.mean(rates):.2f}** | | | | |")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class EpisodeSettings:
    """What every episode of one evaluation shares (each worker gets it once)."""

    out: Path  # <out>/<setting>
    checkpoint_id: dict  # checkpoint_identity(), stored in every record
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
    """Runs and commits episodes, in the main process (``--workers 1``) or in each worker: the policy, loaded once,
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
                          {"checkpoint": s.checkpoint_id, "result": asdict(result)})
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
    (``run_episodes``). ``shard`` ``(K, N)``: only the seeds whose index is K modulo N, summed up in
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
    torch_device = resolve_device(device, "--device")
    policy, info = load_evaluated_policy(checkpoint, torch_device)
    data = info["data"]
    tasks = tasks or data.get("tasks")
    if not tasks:
        raise InputError(f"{checkpoint} does not record its tasks; pass --tasks")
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
    report = {"checkpoint": settings.checkpoint_id, "setting": setting, "seed_start": seed_start,
              "max_keyframes": max_keyframes, "code": code_state(), "tasks": summaries, "episodes": all_rows}
    if shard is not None:
        report["shard"] = {"index": shard[0], "count": shard[1], "episodes": episodes}
        write_json_atomic(shard_results_path(settings.out, shard), report)
        return report
    write_json_atomic(settings.out / "results.json", report)
    write_bytes_atomic(settings.out / "results.md", markdown_table(setting, summaries).encode())
    return report


def build_parser():
    parser = make_parser("eval", __doc__)
    parser.add_argument("--checkpoint", required=True,
                        help="a trainer checkpoint (stage 1 or stage 2), published weights (a .safetensors file "
                             "of python -m eval.publish, its JSON beside it), or `random` for the random-pose "
                             "baseline (eval/baselines.py; give --tasks)")
    parser.add_argument("--tasks", nargs="*", default=None, metavar="TASK",
                        help="tasks to evaluate (default: the tasks the checkpoint was trained on)")
    parser.add_argument("--episodes", type=positive_int, default=25, help="test episodes per task")
    parser.add_argument("--seed-start", type=non_negative_int, default=TEST_SEED_START,
                        help="first test seed (demos use seeds from 0)")
    parser.add_argument("--max-keyframes", type=positive_int, default=25,
                        help="policy steps per episode before it counts as failed")
    parser.add_argument("--perturbation", nargs="*", default=None, metavar="FACTOR",
                        help="Colosseum factor(s), e.g. light_color or all; results go to <out>/<setting>/ "
                             "(default: none, the unperturbed scene)")
    parser.add_argument("--out", default="runs/eval", help="output folder, one <setting>/ folder per perturbation")
    parser.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"],
                        help="where the policy runs (auto: cuda when available)")
    parser.add_argument("--workers", type=positive_int, default=1,
                        help="processes running episodes, each with the policy loaded once and one thread")
    parser.add_argument("--shard", type=shard_spec, default=None, metavar="K/N",
                        help="run only the seeds whose index from --seed-start is K modulo N (K 0-based, "
                             "0 <= K < N; one shard per machine) and write results_shard_K_of_N.json, not "
                             "results.json; copy the shards' --out folders together and rerun without --shard "
                             "for the whole summary (default: every seed)")
    parser.add_argument("--video", action=argparse.BooleanOptionalAction, default=True,
                        help="write <out>/<setting>/<task>/seed_<seed>.mp4 for the first --video-episodes episodes "
                             "of each task")
    parser.add_argument("--video-episodes", type=positive_int, default=VIDEO_EPISODES,
                        help="episodes filmed per task and setting")
    parser.add_argument("--video-every", type=positive_int, default=VIDEO_EVERY,
                        help="control steps between two video frames while the arm moves (rendering them is "
                             "the cost of a video)")
    parser.add_argument("--video-cameras", choices=["front", "all"], default="front",
                        help="the front camera, or all cameras tiled")
    return parser


def check_arguments(args) -> None:
    """Input checks before the checkpoint loads: perturbation and task names, the checkpoint file, ``--out``, the
    device. Raises InputError."""
    if args.perturbation:
        from tasks.perturbations.factors import parse_factor_names

        try:
            parse_factor_names(args.perturbation)
        except ValueError as e:
            raise InputError(f"--perturbation: {e}") from e
    if args.tasks:
        from tasks.solvers.registry import check_task

        for task in args.tasks:
            try:
                check_task(task)
            except InputError as e:
                raise InputError(f"--tasks: {e}") from e
    if args.checkpoint == "random":
        if not args.tasks:
            raise InputError("--checkpoint random (the random-pose baseline) needs --tasks")
    else:
        check_input_file(args.checkpoint, "--checkpoint")
    check_output_dir(args.out, "--out")
    if args.device == "cuda":
        from sam2act_ms.utils.device import resolve_device

        resolve_device(args.device, "--device")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with input_errors(parser):
        check_arguments(args)
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
        from eval.video import VideoOptions

        video = VideoOptions(args.video_episodes, args.video_every, args.video_cameras == "all") if args.video \
            else None
        report = evaluate(args.checkpoint, args.tasks, args.episodes, args.seed_start, args.max_keyframes,
                          args.perturbation, args.out, args.device, video, args.workers, args.shard)
    print(markdown_table(report["setting"], report["tasks"]))
    if args.shard is not None:
        print(f"shard {args.shard[0]}/{args.shard[1]}: -> "
              f"{shard_results_path(Path(args.out) / report['setting'], args.shard)}; copy the shards' --out "
              f"folders together and run the command without --shard for results.json")
    return 0


if __name__ == "__main__":
    # Run the module as ``eval.__main__``, not as ``__main__``: the worker processes of --workers import what they
    # run (``_init_worker``, ``EpisodeJob``, ...) by module name, and multiprocessing does not import a package's
    # ``__main__`` into its spawned processes.
    from eval.__main__ import main as _main

    sys.exit(_main())

"""Generate scripted demonstrations.

    python -m tasks.generate --task ReopenDrawer-v1 --episodes 100 --out data/demos \\
        [--seed-start S] [--workers W] [--shard K/N] [--mcap] [--obs-every N] [--image-size PX] [--variation K]
        [--perturbation FACTOR [FACTOR ...]]

Each seed runs the task's registered demonstrator in a state-only env wrapped in a DemoRecorder, finds the
keyframes in the dense record, re-renders every ``obs_every``-th state and every keyframe in a second env
with cameras, and writes ``<out>/<task>/episodes/seed_<seed>.{h5,json}`` (format: sam2act_ms.data.episode_file),
plus ``seed_<seed>.mcap`` with ``--mcap``. ``<out>/<task>/summary.json`` sums up the requested seed range.

Seeds (``sam2act_ms.data.seeds``): training demos use seeds from ``TRAIN_SEED_START`` (0), the validation demos a
training run scores itself on (``data.eval_demos``) seeds from ``VALIDATION_SEED_START`` (900,000), test/evaluation
episodes seeds from ``TEST_SEED_START`` (1,000,000); a range may not straddle the test boundary, so no test seed is
trained on. Use a separate ``--out`` for each range (summary.json describes the last run's range).

``--shard K/N`` runs only the seeds whose index from --seed-start is K modulo N (K 0-based: 0/2 and 1/2 are the
two halves; one shard per machine, e.g. a SLURM array task) and sums them up in
``<out>/<task>/summary_shard_K_of_N.json``, never summary.json. To merge shards, copy their ``--out`` folders into
one and run the same command without --shard: it reuses every committed episode and writes summary.json.

Re-running is safe: committed episodes are kept, failed seeds are kept as failed (``--retry-failed``
runs them again), and partial or altered episodes (no commit record, size/hash mismatch) are deleted and
generated again, as are episodes and failures recorded by other demonstrator code (``demonstrator_version``).
Output is deterministic per seed when the demonstrator is (screw motions are; mplib
0.1.1 does not expose the seeds of its RRT and IK sampling). A demo counts as succeeded when the
demonstrator returns True and the env's final ``success`` flag agrees; failed demos keep no trajectory.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import inspect
import json
import multiprocessing
import random
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from mani_skill.utils.registration import REGISTERED_ENVS
from tqdm import tqdm

from sam2act_ms.data.episode import Episode, Keyframes
from sam2act_ms.data.episode_file import episode_paths, episode_status, load_episode, write_episode, write_failure
from sam2act_ms.data.mcap_episode import write_episode_mcap
from sam2act_ms.utils.cli import InputError, check_output_dir, input_errors, make_parser, shard_seeds, shard_spec
from sam2act_ms.utils.io import write_json_atomic
from tasks.recording.recorder import DemoRecorder
from tasks.solvers.registry import check_task, get_demonstrator
from tasks.recording.render import ObservationRenderer
from tasks.base import balanced_variation

from sam2act_ms.data.seeds import TEST_SEED_START, TRAIN_SEED_START, VALIDATION_SEED_START  # also importable here

DEFAULT_OBS_EVERY = 10
_REPO_ROOT = Path(__file__).resolve().parents[1]
# Code every demo depends on besides its task and demonstrator: how the arm moves, what is recorded, and how
# keyframes are found (they are stored in the episode).
_DEMO_CODE = ("tasks/planner.py", "tasks/recording/recorder.py", "sam2act_ms/data/keyframes.py")


def demonstrator_version(task: str, perturbed: bool = False) -> str:
    """A digest (16 hex digits) of the source of the code that makes a demo of ``task``: its demonstrator, its
    env class and the bases of ours it inherits, ``_DEMO_CODE`` and, if ``perturbed``, tasks/perturbations.
    An episode recorded under another digest came from other code and is generated again, not reused."""
    files = {_REPO_ROOT / f for f in _DEMO_CODE}
    files.add(Path(inspect.getsourcefile(get_demonstrator(task))).resolve())
    files.update(Path(inspect.getsourcefile(c)).resolve() for c in REGISTERED_ENVS[task].cls.__mro__
                 if c.__module__.split(".")[0] in ("tasks", "sam2act_ms"))
    if perturbed:
        files.update((_REPO_ROOT / "tasks" / "perturbations").glob("*.py"))
    digest = hashlib.sha256()
    for path in sorted(files):
        name = str(path.relative_to(_REPO_ROOT)) if path.is_relative_to(_REPO_ROOT) else path.name
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


@dataclass
class GenerateConfig:
    task: str
    episodes: int = 100
    out: str = "data/demos"
    seed_start: int = TRAIN_SEED_START
    workers: int = 1
    mcap: bool = False
    obs_every: int = DEFAULT_OBS_EVERY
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

    def summary_path(self) -> Path:
        """``<out>/<task>/summary.json``, or ``summary_shard_K_of_N.json`` for a shard (never the whole range's)."""
        name = "summary.json" if self.shard is None else f"summary_shard_{self.shard[0]}_of_{self.shard[1]}.json"
        return Path(self.out) / self.task / name

    def env_kwargs(self) -> dict[str, Any]:
        """gym.make keyword arguments shared by the demo env and the camera env."""
        return {} if self.perturbation is None else {"perturbation": list(self.perturbation)}

    def validate(self) -> None:
        for name in ("episodes", "workers", "obs_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.seed_start < 0:
            raise ValueError(f"seed_start must be >= 0, got {self.seed_start}")
        if self.image_size is not None and self.image_size < 8:
            raise ValueError(f"image_size must be >= 8 pixels, got {self.image_size}")
        if self.shard is not None and not 0 <= self.shard[0] < self.shard[1]:
            raise ValueError(f"shard must be (K, N) with 0 <= K < N, got {self.shard}")
        end = self.seed_start + self.episodes
        if self.seed_start < TEST_SEED_START < end:
            raise ValueError(
                f"seeds {self.seed_start}..{end - 1} straddle TEST_SEED_START={TEST_SEED_START}: train seeds "
                f"must stay below it and test seeds start at it"
            )


class EpisodeGenerator:
    """Runs seeds of one task; builds its two envs (recording and rendering) on first use."""

    def __init__(self, config: GenerateConfig):
        self.config = config
        self.task_dir = Path(config.out) / config.task
        self._recorder: DemoRecorder | None = None
        self._renderer: ObservationRenderer | None = None
        self.version = demonstrator_version(config.task, config.perturbation is not None)

    @property
    def recorder(self) -> DemoRecorder:
        """The state-only recording env (a DemoRecorder), built on first use."""
        if self._recorder is None:
            self._recorder = DemoRecorder(
                gym.make(self.config.task, obs_mode="state_dict", render_backend="none", control_mode="pd_joint_pos",
                         **self.config.env_kwargs())
            )
        return self._recorder

    @property
    def renderer(self) -> ObservationRenderer:
        """The camera env (an ObservationRenderer), built on first use."""
        if self._renderer is None:
            self._renderer = ObservationRenderer(self.config.task, image_size=self.config.image_size,
                                                 **self.config.env_kwargs())
        return self._renderer

    def run(self, seed: int) -> dict[str, Any]:
        """Generate, label, render and commit the episode of ``seed``. Returns a summary row."""
        recorder = self.recorder
        start = time.perf_counter()
        random.seed(seed)
        np.random.seed(seed % 2**32)  # helpers such as trimesh point sampling use the global RNG
        demonstrator = get_demonstrator(self.config.task)
        recorder.clear()
        base = recorder.unwrapped
        variation = self.config.variation
        if variation is None and hasattr(base, "num_variations"):
            variation = balanced_variation(seed, base.num_variations)
        try:
            solved = bool(demonstrator(recorder, seed, variation))
            reason = "" if solved else recorder.failure_reason()
        except Exception as e:  # a crash on one seed is that seed's failure, reported, not the run's end
            solved, reason = False, f"demonstrator raised {type(e).__name__}: {e}"
            print(f"[tasks.generate] seed {seed}: {reason}\n{traceback.format_exc()}", file=sys.stderr)
        traj = recorder.trajectory() if recorder.has_record else None
        if solved and traj is not None and "success" in traj.info and not bool(traj.info["success"][-1]):
            solved, reason = False, "demonstrator returned True but the env's final success flag is False"
        if solved and traj is not None and traj.num_steps == 0:
            solved, reason = False, "demonstrator took no steps"
        if traj is not None and "variation" in traj.info:
            variation = int(traj.info["variation"][-1])
        meta = {"variation": variation, "instruction": getattr(base, "instruction", None),
                "demonstrator_version": self.version}
        if hasattr(base, "variation_anchors"):
            meta["variation_anchors"] = base.variation_anchors()[0].cpu().numpy().round(5).tolist()
        if not solved:
            write_failure(self.task_dir, seed, reason, {**meta, "num_steps": traj.num_steps if traj else 0,
                                                        "generation_seconds": round(time.perf_counter() - start, 3)})
            return {"seed": seed, "status": "failed", "reason": reason, "seconds": time.perf_counter() - start}

        keyframes = Keyframes.from_trajectory(traj)
        frames = np.union1d(np.arange(0, traj.num_steps + 1, self.config.obs_every), keyframes.index)
        observations = self.renderer.render(traj, frames)
        meta.update(
            obs_every=self.config.obs_every,
            cameras=self.renderer.camera_names,
            image_size=self.config.image_size,
            joint_names=[j.get_name() for j in base.agent.robot.get_active_joints()],
            render_env_kwargs=self.renderer.env_kwargs,
            generation_seconds=round(time.perf_counter() - start, 3),
        )
        episode = Episode(traj, keyframes, frames, observations, True, meta)
        spec = recorder.spec
        env_info = {
            "env_id": self.config.task,
            "env_kwargs": dict(spec.kwargs) if spec is not None else {},
            "max_episode_steps": spec.max_episode_steps if spec is not None else None,
        }
        if self.config.mcap:  # before the commit record: a committed episode always has its mcap
            write_episode_mcap(episode, episode_paths(self.task_dir, seed)["mcap"])
        write_episode(self.task_dir, episode, env_info)
        return {
            "seed": seed, "status": "succeeded", "num_keyframes": len(keyframes), "num_steps": traj.num_steps,
            "seconds": time.perf_counter() - start,
        }


SLOWEST_REPORTED = 3
"""How many of the slowest seeds (generation seconds, solved or failed) the summary lists."""

_EPISODE_FIELDS = ("task", "out", "obs_every", "image_size", "variation", "mcap", "perturbation")
"""GenerateConfig fields that shape an episode (the others only choose which seeds run, and how)."""

_WORKER: EpisodeGenerator | None = None


def _init_worker(config: GenerateConfig) -> None:
    global _WORKER
    torch.set_num_threads(1)
    _WORKER = EpisodeGenerator(config)


def _run_in_worker(seed: int) -> dict[str, Any]:
    assert _WORKER is not None
    return _WORKER.run(seed)


def _plan(config: GenerateConfig, task_dir: Path) -> tuple[list[int], dict[str, int]]:
    """Seeds to generate now; deletes partial/corrupt episodes (and stale failures with retry_failed)."""
    todo: list[int] = []
    counts = {"reused": 0, "regenerated_corrupt": 0, "regenerated_stale": 0, "retried_failed": 0}
    version = demonstrator_version(config.task, config.perturbation is not None)
    for seed in config.seeds():
        status, detail = episode_status(task_dir, seed)
        paths = episode_paths(task_dir, seed)
        if status in ("complete", "failed") and _recorded_version(paths, status) != version:
            status = "stale"
            counts["regenerated_stale"] += 1
        if status == "complete":
            counts["reused"] += 1
            if config.mcap and not paths["mcap"].exists():
                write_episode_mcap(load_episode(paths["json"]), paths["mcap"])
            continue
        if status == "failed" and not config.retry_failed:
            counts["reused"] += 1
            continue
        if status == "corrupt":
            print(f"[tasks.generate] seed {seed}: {detail}; regenerating it", file=sys.stderr)
            counts["regenerated_corrupt"] += 1
        if status == "failed":
            counts["retried_failed"] += 1
        for path in paths.values():
            path.unlink(missing_ok=True)
        todo.append(seed)
    if counts["regenerated_stale"]:
        print(f"[tasks.generate] {counts['regenerated_stale']} episode(s) in {task_dir} were recorded by other "
              f"demonstrator code (version {version} now): generating them again", file=sys.stderr)
    return todo, counts


def _recorded_version(paths: dict[str, Path], status: str) -> str | None:
    if status == "complete":
        return json.loads(paths["json"].read_text())["sam2act_ms"].get("demonstrator_version")
    return json.loads(paths["failed"].read_text()).get("demonstrator_version")


def summarize(config: GenerateConfig, task_dir: Path) -> dict[str, Any]:
    """Totals over the seeds of the run (``config.seeds()``: the requested range, or its shard's part), read back
    from the committed records on disk."""
    keyframes, steps, failures, variations, timed = [], [], [], {}, []
    seeds = config.seeds()
    for seed in seeds:
        status, detail = episode_status(task_dir, seed)
        paths = episode_paths(task_dir, seed)
        if status == "complete":
            record = json.loads(paths["json"].read_text())
            seconds = record["sam2act_ms"].get("generation_seconds")
            keyframes.append(record["sam2act_ms"]["num_keyframes"])
            steps.append(record["episodes"][0]["elapsed_steps"])
            variation = record["sam2act_ms"].get("variation")
            variations[str(variation)] = variations.get(str(variation), 0) + 1
        else:
            failures.append({"seed": seed, "status": status, "reason": detail})
            seconds = json.loads(paths["failed"].read_text()).get("generation_seconds") if status == "failed" else None
        if seconds is not None:
            timed.append({"seed": seed, "seconds": seconds, "status": status})
    summary = {
        "task": config.task,
        "seed_start": config.seed_start,
        "episodes_requested": len(seeds),
        "episodes_succeeded": len(keyframes),
        "success_rate": len(keyframes) / len(seeds) if seeds else None,
        "keyframes_mean": float(np.mean(keyframes)) if keyframes else None,
        "keyframes_min": int(np.min(keyframes)) if keyframes else None,
        "keyframes_max": int(np.max(keyframes)) if keyframes else None,
        "steps_mean": float(np.mean(steps)) if steps else None,
        "variations": variations,
        "failures": failures,
        "slowest": sorted(timed, key=lambda row: -row["seconds"])[:SLOWEST_REPORTED],
    }
    if config.shard is not None:
        summary["shard"] = {"index": config.shard[0], "count": config.shard[1], "episodes": config.episodes}
    return summary


def generate(config: GenerateConfig, generator: EpisodeGenerator | None = None) -> dict[str, Any]:
    """Generate (or complete) the episodes of ``config``; writes (``config.summary_path()``) and returns the summary.

    ``generator``: an EpisodeGenerator of the same config whose envs are already built, reused by
    single-process runs (``workers == 1``) that call ``generate`` more than once.
    """
    config.validate()
    check_task(config.task, config.variation)
    start = time.perf_counter()
    task_dir = Path(config.out) / config.task
    todo, counts = _plan(config, task_dir)
    bar = tqdm(total=len(config.seeds()), initial=len(config.seeds()) - len(todo), desc=config.task, unit="demo")
    succeeded_now = 0

    def record(row: dict[str, Any]) -> None:
        nonlocal succeeded_now
        succeeded_now += row["status"] == "succeeded"
        bar.update(1)
        bar.set_postfix(ok=succeeded_now, failed=bar.n - bar.initial - succeeded_now)

    if generator is not None:
        differ = [f for f in _EPISODE_FIELDS if getattr(generator.config, f) != getattr(config, f)]
        if differ:
            raise ValueError(f"generator was built with other {differ} than this config")
    if todo and config.workers == 1:
        generator = generator or EpisodeGenerator(config)
        for seed in todo:
            record(generator.run(seed))
    elif todo:
        context = multiprocessing.get_context("spawn")
        with context.Pool(min(config.workers, len(todo)), initializer=_init_worker, initargs=(config,)) as pool:
            for row in pool.imap_unordered(_run_in_worker, todo):
                record(row)
    bar.close()
    summary = summarize(config, task_dir)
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


def build_parser() -> argparse.ArgumentParser:
    parser = make_parser("tasks.generate", __doc__)
    parser.add_argument("--task", required=True, help="ManiSkill env id with a registered demonstrator")
    parser.add_argument("--episodes", type=int, default=100, help="seeds to run, from --seed-start")
    parser.add_argument("--out", default="data/demos", help="demos root: episodes go to <out>/<task>/episodes/")
    parser.add_argument("--seed-start", type=int, default=TRAIN_SEED_START,
                        help=f"first seed (train: {TRAIN_SEED_START}, validation: {VALIDATION_SEED_START}, "
                             f"test: {TEST_SEED_START})")
    parser.add_argument("--workers", type=int, default=1, help="processes generating seeds in parallel")
    parser.add_argument("--shard", type=shard_spec, default=None, metavar="K/N",
                        help="generate only the seeds whose index from --seed-start is K modulo N (K 0-based, "
                             "0 <= K < N; one shard per machine) and write summary_shard_K_of_N.json, not "
                             "summary.json; copy the shards' --out folders together and rerun without --shard "
                             "for the whole summary (default: every seed)")
    parser.add_argument("--mcap", action="store_true", help="also write one Foxglove MCAP per episode")
    parser.add_argument("--obs-every", type=int, default=DEFAULT_OBS_EVERY,
                        help="render every N-th state besides the keyframes")
    parser.add_argument("--image-size", type=int, default=None,
                        help="camera resolution in pixels, square (default: the task's, 128)")
    parser.add_argument("--variation", type=int, default=None,
                        help="force one variation on every seed (default: cycle them, seed %% variations)")
    parser.add_argument("--perturbation", nargs="+", default=None, metavar="FACTOR",
                        help="Colosseum factor(s) applied to the demos and their observations (e.g. light_color, all); "
                             "use a separate --out per setting (default: none, unperturbed)")
    parser.add_argument("--retry-failed", action="store_true", help="run seeds recorded as failed again")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    config = GenerateConfig(**{f.name: getattr(args, f.name) for f in dataclasses.fields(GenerateConfig)})
    if config.perturbation is not None:
        config.perturbation = tuple(config.perturbation)
    with input_errors(parser):
        try:  # the config's own checks, then the task's; an unknown or inapplicable factor is gym.make's ValueError
            config.validate()
            check_task(config.task, config.variation)
            if config.perturbation is not None:
                gym.make(config.task, obs_mode="none", render_backend="none", **config.env_kwargs()).close()
        except ValueError as e:
            raise InputError(str(e)) from e
        check_output_dir(config.out, "--out")
    summary = generate(config)
    rate = "–" if summary["success_rate"] is None else f"{summary['success_rate']:.2f}"  # None: a shard without seeds
    print(
        f"{config.task}: {summary['episodes_succeeded']}/{summary['episodes_requested']} succeeded "
        f"(success_rate {rate}), keyframes_mean {summary['keyframes_mean']}, "
        f"{summary['seconds']} s -> {config.summary_path()}"
    )
    if summary["slowest"]:
        print("slowest: " + ", ".join(f"seed {r['seed']} {r['seconds']:.1f} s ({r['status']})" for r in summary["slowest"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Demonstrator success, keyframes and time per demo for The Colosseum suite, on seeds no test uses.

    python -m tasks.colosseum.measure [episodes=100] [seed_start=600000] [tasks=CloseBox-v1,...] [workers=2]
        [out=results/colosseum_demonstrators.json]

Each task's demonstrator runs state-only through the same recorder as ``tasks.generate`` (variation
``seed % variations``, as generate gives it, and the same step budget, ``DemoRecorder.max_steps``), and the
keyframes are counted with generate's rule. Prints a Markdown table: task, succeeded / episodes, success rate,
keyframes_mean (over the solved demos), seconds per demo, the slowest demo's seed and seconds, and the peak resident
memory of the processes that ran the task (each chunk of seeds runs in a fresh process). Every failed seed (one
that stops on the budget, raises, or returns False) has its reason in the JSON, as tasks.generate records it.
"""
from __future__ import annotations

import resource
import sys
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from sam2act_ms.data.seeds import COLOSSEUM_CHECK_SEED_START
from sam2act_ms.data.task_ids import COLOSSEUM_TASKS
from sam2act_ms.utils.cli import at_least, check_output_file, parse_command, setting, some_of

if TYPE_CHECKING:
    from tasks.recording.recorder import DemoRecorder

PROG = "tasks.colosseum.measure"


@dataclass
class MeasureConfig:
    tasks: list[str] = setting(factory=lambda: list(COLOSSEUM_TASKS), help="Colosseum tasks to measure")
    episodes: int = setting(100, help="seeds per task, from seed_start")
    seed_start: int = setting(COLOSSEUM_CHECK_SEED_START,
                              help="first seed (the Colosseum demonstrator checks' range: seeds no test uses)")
    workers: int = setting(1, help="processes, each running whole chunks of seeds")
    out: str | None = setting(None, help="also write the summary JSON here, atomically (null: the table only)")

    def check(self) -> None:
        some_of("tasks", self.tasks, COLOSSEUM_TASKS)
        at_least("episodes", self.episodes, 1)
        at_least("seed_start", self.seed_start, 0)
        at_least("workers", self.workers, 1)
        if self.out is not None:
            check_output_file(self.out, "out")


_RECORDERS: dict[str, DemoRecorder] = {}


def run_seeds(job: tuple[str, list[int]]) -> tuple[str, list[dict]]:
    """One row per seed: seed, success, keyframes (solved demos only), seconds, the process's peak resident memory
    so far (MiB) and, for a failed seed that raised, the reason."""
    import gymnasium as gym

    import tasks.envs  # noqa: F401  (registers the task pack)
    from sam2act_ms.data.episode import Keyframes
    from tasks.base import balanced_variation
    from tasks.recording.recorder import DemoRecorder
    from tasks.solvers.registry import get_demonstrator

    env_id, seeds = job
    if env_id not in _RECORDERS:
        _RECORDERS[env_id] = DemoRecorder(gym.make(env_id, obs_mode="state_dict", render_backend="none",
                                                   control_mode="pd_joint_pos"))
    recorder = _RECORDERS[env_id]
    solve = get_demonstrator(env_id)
    rows = []
    for seed in seeds:
        start = time.perf_counter()
        recorder.clear()
        np.random.seed(seed % 2**32)
        reason = None
        try:
            solved = bool(solve(recorder, seed, balanced_variation(seed, recorder.unwrapped.num_variations)))
        except Exception as e:  # noqa: BLE001 -- as tasks.generate: one seed's crash is that seed's failure
            solved, reason = False, f"{type(e).__name__}: {e}"
        if not solved and reason is None:
            reason = recorder.failure_reason()
        row = {"seed": seed, "success": solved, "seconds": round(time.perf_counter() - start, 3),
               "peak_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}
        if reason is not None:
            row["reason"] = reason
        if solved:
            row["keyframes"] = len(Keyframes.from_trajectory(recorder.trajectory()))
        rows.append(row)
    return env_id, rows


def summarize(rows: list[dict]) -> dict:
    solved = [r for r in rows if r["success"]]
    slowest = max(rows, key=lambda r: r["seconds"])
    return {
        "episodes": len(rows), "succeeded": len(solved), "success_rate": round(len(solved) / len(rows), 4),
        "keyframes_mean": round(float(np.mean([r["keyframes"] for r in solved])), 2) if solved else None,
        "seconds_per_demo": round(float(np.mean([r["seconds"] for r in rows])), 3),
        "slowest_seed": slowest["seed"], "slowest_seconds": slowest["seconds"],
        "peak_mib": max(r["peak_mib"] for r in rows),
        "failed_seeds": [r["seed"] for r in rows if not r["success"]],
        "failure_reasons": {str(r["seed"]): r["reason"] for r in rows if "reason" in r},
    }


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, MeasureConfig, argv)
    import multiprocessing

    from sam2act_ms.utils.io import write_json_atomic

    seeds = list(range(config.seed_start, config.seed_start + config.episodes))
    chunk = max(1, -(-len(seeds) // 4))
    jobs = [(t, seeds[i:i + chunk]) for t in config.tasks for i in range(0, len(seeds), chunk)]
    start = time.time()
    # A fresh process per chunk (maxtasksperchild=1), so that a chunk's peak memory is its task's alone.
    rows: dict[str, list[dict]] = {}
    with multiprocessing.get_context("spawn").Pool(config.workers, maxtasksperchild=1) as pool:
        for done, (env_id, part) in enumerate(pool.imap_unordered(run_seeds, jobs), 1):
            rows.setdefault(env_id, []).extend(part)
            print(f"[{done}/{len(jobs)}] {env_id}: {sum(r['success'] for r in part)}/{len(part)} "
                  f"({time.time() - start:.0f} s)", file=sys.stderr, flush=True)
    summary = {t: summarize(sorted(rows[t], key=lambda r: r["seed"])) for t in config.tasks}
    print("| task | succeeded | success_rate | keyframes_mean | seconds per demo | slowest (seed: s) | peak MiB |\n"
          "|---|---|---|---|---|---|---|")
    for t, s in summary.items():
        print(f"| `{t}` | {s['succeeded']}/{s['episodes']} | {s['success_rate']:.2f} | {s['keyframes_mean']} | "
              f"{s['seconds_per_demo']:.2f} | {s['slowest_seed']}: {s['slowest_seconds']:.1f} | {s['peak_mib']:.0f} |")
    if config.out:
        write_json_atomic(config.out, {"seeds": [seeds[0], seeds[-1]], "workers": config.workers, "tasks": summary})
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Demonstrator success under every Colosseum setting: the check that perturbations keep the tasks solvable.

    python -m tasks.perturbations.report --seeds 20 [--tasks ReopenDrawer-v1 ...] [--settings none mo_size ...]
                                         [--seed-start 500000] [--workers 2] [--json out.json]

Runs each task's scripted demonstrator on seeds ``seed-start .. seed-start + seeds - 1`` under each setting
(``none``, the 14 factors, ``all``) and prints a Markdown table, task x setting -> success. The envs have a
renderer but no cameras in the observation (``obs_mode="none"``, ``render_backend="cpu"``), so the visual
factors really repaint, relight and move cameras each episode although the state-only demonstrator cannot see
them. A factor that does not apply to a task reads "n/a".
"""
from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from typing import Iterable

import gymnasium as gym

import tasks
from sam2act_ms.data.seeds import MEMORYBENCH_CHECK_SEED_START
from sam2act_ms.utils.io import write_json_atomic
from tasks.solvers.registry import get_demonstrator
from tasks.perturbations import SETTINGS, applicable_factors

REQUIRED_RATE = 0.95
_ENVS: dict[str, gym.Env] = {}


def run_demos(job: tuple[str, str, list[int]]) -> tuple[str, str, dict[int, bool]]:
    """Demonstrator success per seed for one (task, setting); envs are kept per process."""
    env_id, setting, seeds = job
    if env_id not in _ENVS:
        _ENVS[env_id] = gym.make(env_id, obs_mode="none", render_backend="cpu", control_mode="pd_joint_pos")
    env = _ENVS[env_id]
    env.unwrapped.set_perturbation(setting)
    solve = get_demonstrator(env_id)
    return env_id, setting, {seed: bool(solve(env, seed, None)) for seed in seeds}


def markdown_table(results: dict[str, dict[str, dict[int, bool]]], env_ids: list[str], settings: list[str]) -> str:
    """Rows: settings; columns: tasks; cells "rate (successes/seeds)", bold below REQUIRED_RATE, n/a if absent."""
    lines = ["| setting | " + " | ".join(env_ids) + " |", "|---|" + "---|" * len(env_ids)]
    for setting in settings:
        cells = []
        for env_id in env_ids:
            outcome = results.get(env_id, {}).get(setting)
            if outcome is None:
                cells.append("n/a")
                continue
            wins, total = sum(outcome.values()), len(outcome)
            cell = f"{100 * wins / total:.0f}% ({wins}/{total})"
            cells.append(f"**{cell}**" if wins < REQUIRED_RATE * total else cell)
        lines.append(f"| {setting} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def jobs_for(env_ids: Iterable[str], settings: Iterable[str], seeds: list[int], chunk: int) -> list:
    jobs = []
    for env_id in env_ids:
        applicable = set(applicable_factors(env_id)) | {"none", "all"}
        for setting in settings:
            if setting in applicable:
                jobs.extend((env_id, setting, seeds[i:i + chunk]) for i in range(0, len(seeds), chunk))
    return jobs


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=list(tasks.MEMORYBENCH_TASKS),
                        choices=list(tasks.MEMORYBENCH_TASKS) + list(tasks.COLOSSEUM_TASKS))
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    parser.add_argument("--seeds", type=int, default=20, help="number of seeds per (task, setting)")
    parser.add_argument("--seed-start", type=int, default=MEMORYBENCH_CHECK_SEED_START,
                        help=f"first seed (default: the demonstrator checks' range, {MEMORYBENCH_CHECK_SEED_START}, "
                             "seeds no demonstrator was tuned on)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--json", default=None, help="also write {task: {setting: {seed: success}}} here")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.workers < 1:
        parser.error("--seeds and --workers must be >= 1")

    seeds = list(range(args.seed_start, args.seed_start + args.seeds))
    jobs = jobs_for(args.tasks, args.settings, seeds, chunk=max(1, -(-len(seeds) // 2)))
    results: dict[str, dict[str, dict[int, bool]]] = {}
    start = time.time()
    if args.workers == 1:
        outcomes = map(run_demos, jobs)
    else:
        pool = multiprocessing.get_context("spawn").Pool(args.workers)
        outcomes = pool.imap_unordered(run_demos, jobs)
    for done, (env_id, setting, per_seed) in enumerate(outcomes, 1):
        results.setdefault(env_id, {}).setdefault(setting, {}).update(per_seed)
        print(f"[{done}/{len(jobs)}] {env_id} {setting}: {sum(per_seed.values())}/{len(per_seed)} "
              f"({time.time() - start:.0f} s)", file=sys.stderr, flush=True)
    demos = sum(len(job[2]) for job in jobs)
    print(markdown_table(results, args.tasks, args.settings))
    print(f"\n{demos} demos in {time.time() - start:.0f} s with {args.workers} worker(s); "
          f"seeds {seeds[0]}..{seeds[-1]}")
    if args.json:
        write_json_atomic(args.json, {t: {s: {str(k): v for k, v in o.items()} for s, o in r.items()}
                                      for t, r in results.items()})


if __name__ == "__main__":
    main()

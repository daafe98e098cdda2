"""Demonstrator success under every Colosseum setting: the check that perturbations keep the tasks solvable.

    python -m tasks.perturbations.report [episodes=20] [tasks=ReopenDrawer-v1,...] [settings=none,mo_size,...]
        [seed_start=500000] [workers=2] [out=out.json]

Runs each task's scripted demonstrator on seeds ``seed_start .. seed_start + episodes - 1`` under each setting
(``none``, the 14 factors, ``all``) and prints a Markdown table, task x setting -> success. The envs have a
renderer but no cameras in the observation (``obs_mode="none"``, ``render_backend="cpu"``), so the visual
factors really repaint, relight and move cameras each episode although the state-only demonstrator cannot see
them. A factor that does not apply to a task reads "n/a".
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable

from sam2act_ms.data.seeds import MEMORYBENCH_CHECK_SEED_START
from sam2act_ms.data.task_ids import COLOSSEUM_TASKS, MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import at_least, check_output_file, parse_command, setting, some_of
from tasks.perturbations.config import applicable_factors
from tasks.perturbations.factors import SETTINGS

if TYPE_CHECKING:
    import gymnasium as gym

PROG = "tasks.perturbations.report"


@dataclass
class ReportConfig:
    tasks: list[str] = setting(factory=lambda: list(MEMORYBENCH_TASKS),
                               help="tasks to check (MemoryBench or Colosseum env ids)")
    settings: list[str] = setting(factory=lambda: list(SETTINGS),
                                  help="Colosseum settings to run: none, factor names, all")
    episodes: int = setting(20, help="seeds per (task, setting), from seed_start")
    seed_start: int = setting(MEMORYBENCH_CHECK_SEED_START,
                              help="first seed (the demonstrator checks' range: seeds no demonstrator was tuned on)")
    workers: int = setting(1, help="processes running (task, setting) chunks in parallel")
    out: str | None = setting(None, help="also write {task: {setting: {seed: success}}} here as JSON (null: the "
                                         "table only)")

    def check(self) -> None:
        some_of("tasks", self.tasks, MEMORYBENCH_TASKS + COLOSSEUM_TASKS)
        some_of("settings", self.settings, SETTINGS)
        at_least("episodes", self.episodes, 1)
        at_least("seed_start", self.seed_start, 0)
        at_least("workers", self.workers, 1)
        if self.out is not None:
            check_output_file(self.out, "out")


REQUIRED_RATE = 0.95
_ENVS: dict[str, gym.Env] = {}
"""This process's env per task."""


def run_demos(job: tuple[str, str, list[int]]) -> tuple[str, str, dict[int, bool]]:
    """Demonstrator success per seed for one (task, setting); envs are kept per process."""
    import gymnasium as gym

    import tasks.envs  # noqa: F401  (registers the task pack)
    from tasks.solvers.registry import get_demonstrator

    env_id, setting_name, seeds = job
    if env_id not in _ENVS:
        _ENVS[env_id] = gym.make(env_id, obs_mode="none", render_backend="cpu", control_mode="pd_joint_pos")
    env = _ENVS[env_id]
    env.unwrapped.set_perturbation(setting_name)
    solve = get_demonstrator(env_id)
    return env_id, setting_name, {seed: bool(solve(env, seed, None)) for seed in seeds}


def markdown_table(results: dict[str, dict[str, dict[int, bool]]], env_ids: list[str], settings: list[str]) -> str:
    """Rows: settings; columns: tasks; cells "rate (successes/seeds)", bold below REQUIRED_RATE, n/a if absent."""
    lines = ["| setting | " + " | ".join(env_ids) + " |", "|---|" + "---|" * len(env_ids)]
    for setting_name in settings:
        cells = []
        for env_id in env_ids:
            outcome = results.get(env_id, {}).get(setting_name)
            if outcome is None:
                cells.append("n/a")
                continue
            wins, total = sum(outcome.values()), len(outcome)
            cell = f"{100 * wins / total:.0f}% ({wins}/{total})"
            cells.append(f"**{cell}**" if wins < REQUIRED_RATE * total else cell)
        lines.append(f"| {setting_name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def jobs_for(env_ids: Iterable[str], settings: Iterable[str], seeds: list[int], chunk: int) -> list:
    jobs = []
    for env_id in env_ids:
        applicable = set(applicable_factors(env_id)) | {"none", "all"}
        for setting_name in settings:
            if setting_name in applicable:
                jobs.extend((env_id, setting_name, seeds[i:i + chunk]) for i in range(0, len(seeds), chunk))
    return jobs


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, ReportConfig, argv)
    import multiprocessing

    from sam2act_ms.utils.io import write_json_atomic

    seeds = list(range(config.seed_start, config.seed_start + config.episodes))
    jobs = jobs_for(config.tasks, config.settings, seeds, chunk=max(1, -(-len(seeds) // 2)))
    results: dict[str, dict[str, dict[int, bool]]] = {}
    start = time.time()
    pool = multiprocessing.get_context("spawn").Pool(config.workers) if config.workers > 1 else None
    outcomes = pool.imap_unordered(run_demos, jobs) if pool else map(run_demos, jobs)
    for done, (env_id, setting_name, per_seed) in enumerate(outcomes, 1):
        results.setdefault(env_id, {}).setdefault(setting_name, {}).update(per_seed)
        print(f"[{done}/{len(jobs)}] {env_id} {setting_name}: {sum(per_seed.values())}/{len(per_seed)} "
              f"({time.time() - start:.0f} s)", file=sys.stderr, flush=True)
    if pool:
        pool.close()
    demos = sum(len(job[2]) for job in jobs)
    print(markdown_table(results, config.tasks, config.settings))
    print(f"\n{demos} demos in {time.time() - start:.0f} s with {config.workers} worker(s); "
          f"seeds {seeds[0]}..{seeds[-1]}")
    if config.out:
        write_json_atomic(config.out, {t: {s: {str(k): v for k, v in o.items()} for s, o in r.items()}
                                       for t, r in results.items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())

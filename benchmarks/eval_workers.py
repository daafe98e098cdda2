"""Closed-loop evaluation throughput, one worker process against several, measured in one run on the same episodes.

    python -m benchmarks.eval_workers [checkpoint=results/weights/colosseum/sam2act.safetensors]
        [tasks=CloseBox-v1,ReachAndDrag-v1] [episodes=10] [workers=[1,2]] [seed_start=680000]

Runs ``python -m eval`` once per ``workers`` value (a fresh process each, videos off) into its own scratch folder,
times it from start to exit (process start, policy load and every env build included, as a user waits for it), and
prints a Markdown table of episodes per minute. Then checks that every run gave the same records (success,
keyframes, planning failures, subgoals per seed): the workers change the speed, never the outcome. Numbers depend
on the machine and its load; nothing here asserts a speed. The seeds are measurement seeds, not the test seeds.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from sam2act_ms.utils.cli import InputError, at_least, parse_command, setting

PROG = "benchmarks.eval_workers"
OUTCOME = ("success", "keyframes", "planning_failures", "subgoals")


@dataclass
class EvalWorkersConfig:
    checkpoint: str = setting("results/weights/colosseum/sam2act.safetensors",
                              help="the policy evaluated (published weights or a trainer checkpoint)")
    tasks: list[str] = setting(factory=lambda: ["CloseBox-v1", "ReachAndDrag-v1"], help="tasks evaluated")
    episodes: int = setting(10, help="episodes per task")
    workers: list[int] = setting(factory=lambda: [1, 2], help="the worker counts compared, each a run of its own")
    seed_start: int = setting(680000, help="first seed")

    def check(self) -> None:
        at_least("episodes", self.episodes, 1)
        if not self.tasks:
            raise InputError("tasks is empty; name at least one task")
        if not self.workers:
            raise InputError("workers is empty; name at least one worker count, e.g. [1,2]")
        for count in self.workers:
            at_least("workers", count, 1)
        if not Path(self.checkpoint).is_file():
            raise InputError(f"checkpoint={self.checkpoint!r}: no such file")


def outcomes(root: Path) -> dict[tuple[str, str], tuple]:
    """``{(task, record file): outcome}`` of the records ``python -m eval`` wrote under ``root/none``."""
    found = {}
    for path in sorted((root / "none").glob("*/seed_*.json")):
        result = json.loads(path.read_text())["result"]
        found[(path.parent.name, path.name)] = tuple(json.dumps(result.get(k), sort_keys=True) for k in OUTCOME)
    return found


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, EvalWorkersConfig, argv)
    n = len(config.tasks) * config.episodes
    rows, records = [], {}
    with tempfile.TemporaryDirectory(prefix="eval_workers_") as scratch:
        for count in config.workers:
            out = Path(scratch) / f"workers_{count}"
            command = [sys.executable, "-m", "eval", f"checkpoint={config.checkpoint}",
                       f"tasks={','.join(config.tasks)}", f"episodes={config.episodes}",
                       f"seed_start={config.seed_start}", f"workers={count}", "video=false", f"out={out}"]
            start = time.perf_counter()
            done = subprocess.run(command, capture_output=True, text=True)
            seconds = time.perf_counter() - start
            if done.returncode != 0:
                print(done.stderr[-4000:], file=sys.stderr)
                print(f"{PROG}: python -m eval with workers={count} failed (exit {done.returncode})", file=sys.stderr)
                return 1
            records[count] = outcomes(out)
            if len(records[count]) != n:
                print(f"{PROG}: workers={count} wrote {len(records[count])} records, expected {n}", file=sys.stderr)
                return 1
            rows.append((count, seconds))
    base = rows[0][1]
    print(f"{n} episodes ({', '.join(config.tasks)} x {config.episodes}, seeds from {config.seed_start}), "
          f"{Path(config.checkpoint).name}:\n")
    print("| workers | wall s | episodes / min | speed-up |\n|---|---|---|---|")
    for count, seconds in rows:
        print(f"| {count} | {seconds:.1f} | {60 * n / seconds:.1f} | {base / seconds:.2f}x |")
    first = records[config.workers[0]]
    same = all(records[count] == first for count in config.workers[1:])
    solved = sum(json.loads(outcome[0]) is True for outcome in first.values())
    print(f"\nsolved {solved}/{n}; the records of every run agree: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

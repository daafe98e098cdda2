"""Seeded fault injection: each command of the pipeline (``tasks.generate``, ``trainer.stage1``, ``trainer.stage2``,
``eval``) is killed with SIGKILL at random moments, several times, then run again to completion; its final files
must equal those of an uninterrupted run of the same command (episode h5 bytes and commit records, checkpoint
tensors and metrics, evaluation results), every rerun must succeed, and nothing may be left beside them but the
unfinished temporaries of the atomic writes, which nothing reads.

The kill moments are drawn per command from ``random.Random(f"{SEED}:{command}")``, uniformly between 1 s and the
duration of the uninterrupted run (measured first), on the command's CPU clock (its process group's user + system
time), so that a draw lands at the same point of the work however loaded the machine is; a kill drawn after the
command ended counts as an uninterrupted try. SIGKILL goes to the command's whole process group (its worker
processes too), as an out-of-memory kill or a power cut would end them. Sizes are the smallest of the other tests:
2 ReopenDrawer demos at 64², a few training steps of the CPU-scale networks, 2 closed-loop episodes of 2 keyframes.
"""
from __future__ import annotations

import json
import os
import random
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import torch

from trainer.checkpoint import read_intact

pytestmark = [pytest.mark.slow, pytest.mark.render]

REPO = Path(__file__).resolve().parents[1]
SEED = 20261221
KILLS = 3  # SIGKILLs per command before the run that goes to the end
TASK = "ReopenDrawer-v1"
RUN_TIMEOUT_S = 3600  # one command's run to completion, at the worst (a loaded 2-core machine)
ATOMIC_LEFTOVER = re.compile(r"\..+\.tmp|\..+\.partial-\d+")  # atomic_path's temporary files, build_replay's folders


def command_env() -> dict[str, str]:
    """One intra-op thread: the trainers' resumes are bit-identical to uninterrupted runs with it
    (docs/training.md, Resume)."""
    return {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def group_cpu_seconds(group: int) -> float:
    """CPU seconds (user + system) spent so far by the live processes of process group ``group``, with the
    children they have reaped (Linux ``/proc``)."""
    ticks = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()  # after "pid (comm)": state ppid pgrp ...
        except (OSError, IndexError):  # it ended meanwhile
            continue
        if int(fields[2]) == group:
            ticks += sum(int(f) for f in fields[11:15])  # utime stime cutime cstime
    return ticks / os.sysconf("SC_CLK_TCK")


def children_cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(argv: list[str], log: Path, kill_at: float | None = None) -> tuple[str, float]:
    """Run ``argv`` in its own process group, its output to ``log``, and SIGKILL the group once it has spent
    ``kill_at`` CPU seconds, unless it ends first -> ("killed" | "finished", CPU seconds spent). A finished run
    must exit 0."""
    cpu_before = children_cpu_seconds()
    deadline = time.monotonic() + RUN_TIMEOUT_S
    with log.open("ab") as out:
        out.write(f"\n$ {' '.join(argv)}  (kill at {kill_at} CPU s)\n".encode())
        out.flush()
        proc = subprocess.Popen(argv, cwd=REPO, env=command_env(), stdout=out, stderr=subprocess.STDOUT,
                                preexec_fn=os.setpgrp)  # its own process group: the kill reaches its workers
        try:
            while proc.poll() is None:
                if kill_at is not None and (spent := group_cpu_seconds(proc.pid)) >= kill_at:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
                    return "killed", spent
                assert time.monotonic() < deadline, f"{argv} ran past {RUN_TIMEOUT_S} s; log: {log}"
                time.sleep(0.25)
        finally:
            if proc.poll() is None:  # the test itself failed or was interrupted: take the command down with it
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    assert proc.returncode == 0, f"{argv} exited {proc.returncode}:\n{log.read_text()[-4000:]}"
    return "finished", children_cpu_seconds() - cpu_before


def run_with_kills(name: str, argv: list[str], estimate: float, log: Path) -> list[str]:
    """Up to ``KILLS`` tries of ``argv``, each killed at a seeded random moment of its CPU clock in [1 s,
    ``estimate``], then one run to the end -> what happened to each (also printed). A try that ends before its
    kill completes the command's output, so the tries stop there (more could only rerun a finished command,
    which the last run does once)."""
    rng = random.Random(f"{SEED}:{name}")
    history = []
    for _ in range(KILLS):
        moment = rng.uniform(1.0, max(estimate, 1.0))
        outcome, seconds = run_once(argv, log, kill_at=moment)
        history.append(f"{outcome} at {seconds:.1f} CPU s (kill drawn at {moment:.1f})")
        if outcome == "finished":
            break
    outcome, seconds = run_once(argv, log)
    history.append(f"rerun {outcome} in {seconds:.1f} CPU s")
    print(f"{name}: uninterrupted {estimate:.1f} CPU s; " + "; ".join(history))
    return history


def tree(root: Path, skip: tuple[str, ...] = ()) -> set[str]:
    """Every file under ``root`` (relative), leaving out the folders named in ``skip``."""
    return {str(p.relative_to(root)) for p in root.rglob("*")
            if p.is_file() and not any(part in skip for part in p.relative_to(root).parts)}


def assert_same_files_but_leftovers(straight: Path, faulted: Path, skip: tuple[str, ...] = ()) -> list[str]:
    """The faulted tree has every file of the straight one and, besides, only atomic-write leftovers (under
    names no reader globs for) -> those leftovers."""
    ours, theirs = tree(straight, skip), tree(faulted, skip)
    assert ours <= theirs, f"missing after the kills: {sorted(ours - theirs)}"
    extra = sorted(theirs - ours)
    strays = [p for p in extra if not any(ATOMIC_LEFTOVER.fullmatch(part) for part in Path(p).parts)]
    assert not strays, f"files an uninterrupted run does not write: {strays}"
    return extra


def assert_same(a: Any, b: Any, where: str = "") -> None:
    """Nested dicts / lists / tensors / numbers equal, tensors bit for bit."""
    if isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b), where
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), (where, sorted(a), sorted(b))
        for k in a:
            assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    else:
        assert a == b, (where, a, b)


def timed(argv: list[str], log: Path) -> float:
    """The uninterrupted run -> the CPU seconds it spent (the kills' time scale)."""
    return run_once(argv, log)[1]


def generate_argv(out: Path) -> list[str]:
    return [sys.executable, "-m", "tasks.generate", f"tasks={TASK}", "episodes=2", f"out={out}", "obs_every=20",
            "image_size=64"]


def stage1_argv(demos: Path, replay: Path, run_dir: Path) -> list[str]:
    return [sys.executable, "-m", "trainer.stage1", "--config", "configs/train/stage1_cpu.yaml",
            f"data.demos={demos}", f"data.tasks=[{TASK}]", f"data.replay={replay}", "data.starts_every=20",
            "batch_size=4", "optim.warmup_steps=2", f"run.dir={run_dir}", "run.steps=6", "run.log_every=1",
            "run.image_every=0", "run.checkpoint_every=2", "run.device=cpu"]


def stage2_argv(demos: Path, replay: Path, init: Path, run_dir: Path) -> list[str]:
    return [sys.executable, "-m", "trainer.stage2", "--config", "configs/train/stage2_cpu.yaml", f"init={init}",
            "window=2", f"data.demos={demos}", f"data.tasks=[{TASK}]", f"data.replay={replay}",
            "data.starts_every=20", "optim.warmup_steps=1", f"run.dir={run_dir}", "run.steps=4", "run.log_every=1",
            "run.image_every=0", "run.checkpoint_every=1", "run.device=cpu"]


def eval_argv(checkpoint: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "eval", f"checkpoint={checkpoint}", "episodes=2", "max_keyframes=2", "video=false",
            f"out={out}"]


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("faults")


@pytest.fixture(scope="module")
def demos(root) -> tuple[Path, float]:
    """The uninterrupted demo generation -> (its demos root, the CPU seconds it spent)."""
    out = root / "demos"
    return out, timed(generate_argv(out), root / "generate_straight.log")


@pytest.fixture(scope="module")
def stage1_run(root, demos) -> tuple[Path, float]:
    run_dir = root / "stage1"
    return run_dir, timed(stage1_argv(demos[0], root / "replay", run_dir), root / "stage1_straight.log")


def episode_record(path: Path) -> dict:
    """An episode's commit record less the one field that times its generation."""
    record = json.loads(path.read_text())
    record["sam2act_ms"].pop("generation_seconds")
    return record


def test_killed_demo_generation_reruns_to_the_same_episode_bytes(root, demos):
    straight, estimate = demos
    faulted = root / "demos_killed"
    run_with_kills("tasks.generate", generate_argv(faulted), estimate, root / "generate_killed.log")
    leftovers = assert_same_files_but_leftovers(straight, faulted)
    episodes = sorted((straight / TASK / "episodes").glob("seed_*"))
    assert [p.name for p in episodes] == ["seed_0000000.h5", "seed_0000000.json", "seed_0000001.h5",
                                          "seed_0000001.json"]
    for path in episodes:
        twin = faulted / TASK / "episodes" / path.name
        if path.suffix == ".h5":
            assert path.read_bytes() == twin.read_bytes(), path.name
        else:
            assert episode_record(path) == episode_record(twin), path.name
    summary = json.loads((faulted / TASK / "summary.json").read_text())
    assert summary["episodes_succeeded"] == 2, summary
    print(f"tasks.generate leftovers: {leftovers}")


def assert_same_training(straight: Path, faulted: Path) -> list[str]:
    """Checkpoints (every tensor of the model, optimizer, schedule and RNG, bit for bit; the config but its
    paths) and metrics equal."""
    leftovers = assert_same_files_but_leftovers(straight, faulted, skip=("tensorboard",))
    names = sorted(p.name for p in (straight / "checkpoints").glob("*.pt"))
    for name in names:
        ours, theirs = read_intact(straight / "checkpoints" / name), read_intact(faulted / "checkpoints" / name)
        for state in (ours, theirs):
            del state["config"]["run"]["dir"], state["config"]["data"]["replay"]
        for key in ("stage", "step", "config", "model", "optimizer", "scheduler", "rng"):
            assert_same(ours[key], theirs[key], f"{name}:{key}")
    metrics = [(d / "metrics.jsonl").read_text() for d in (straight, faulted)]
    assert metrics[0] == metrics[1]
    summaries = [json.loads((d / "summary.json").read_text()) for d in (straight, faulted)]
    assert summaries[1]["steps"] == summaries[0]["steps"] and not summaries[1]["interrupted"]
    assert summaries[1]["final"] == summaries[0]["final"]
    return leftovers


def test_killed_stage1_reruns_to_the_same_checkpoints(root, demos, stage1_run):
    straight, estimate = stage1_run
    faulted = root / "stage1_killed"
    replay = root / "replay_killed"  # its own replay: the kills may land in its build too
    run_with_kills("trainer.stage1", stage1_argv(demos[0], replay, faulted), estimate, root / "stage1_killed.log")
    leftovers = assert_same_training(straight, faulted)
    records = [json.loads((r / "replay.json").read_text()) for r in (root / "replay", replay)]
    assert records[0] == records[1]
    print(f"trainer.stage1 leftovers: {leftovers} {sorted(p.name for p in root.glob('.replay_killed*'))}")


def test_killed_stage2_reruns_to_the_same_checkpoints(root, demos, stage1_run):
    init = stage1_run[0] / "checkpoints/last.pt"
    straight, faulted = root / "stage2", root / "stage2_killed"
    estimate = timed(stage2_argv(demos[0], root / "replay", init, straight), root / "stage2_straight.log")
    run_with_kills("trainer.stage2", stage2_argv(demos[0], root / "replay", init, faulted), estimate,
                   root / "stage2_killed.log")
    print(f"trainer.stage2 leftovers: {assert_same_training(straight, faulted)}")


def episode_results(out: Path) -> dict[str, Any]:
    """What an evaluation found, less its timings: every committed episode's result (its trace included) and
    results.json's tables."""
    setting = out / "none"
    records = {p.name: json.loads(p.read_text()) for p in sorted((setting / TASK).glob("seed_*.json"))}
    for record in records.values():
        record["result"].pop("seconds")
    report = json.loads((setting / "results.json").read_text())
    for row in report["episodes"][TASK]:
        row.pop("seconds")
    return {"records": records, "report": report, "table": (setting / "results.md").read_text()}


def test_killed_evaluation_reruns_to_the_same_results(root, stage1_run):
    checkpoint = stage1_run[0] / "checkpoints/last.pt"
    straight, faulted = root / "eval", root / "eval_killed"
    estimate = timed(eval_argv(checkpoint, straight), root / "eval_straight.log")
    run_with_kills("eval", eval_argv(checkpoint, faulted), estimate, root / "eval_killed.log")
    leftovers = assert_same_files_but_leftovers(straight, faulted)
    ours, theirs = episode_results(straight), episode_results(faulted)
    assert sorted(ours["records"]) == ["seed_1000000.json", "seed_1000001.json"]
    assert_same(ours, theirs, "eval")
    print(f"eval leftovers: {leftovers}")

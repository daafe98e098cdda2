"""Parallel and sharded runs: ``python -m eval workers=N`` commits the records one process does, a killed
evaluation resumes without running a committed episode again, and the shards of ``python -m eval shard=K/N`` and
``python -m tasks.generate shard=K/N``, copied into one folder, are the whole run: the command without shard
runs nothing again and writes the whole summary."""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import eval.__main__ as eval_cli
from eval.runner import EpisodeRunner
from sam2act_ms.utils.cli import SHARD_FORM, InputError, parse_shard
from tasks.generate import main as generate_main
from tasks.generation.config import GenerateConfig
from tasks.generation.run import generate
from test_eval import checkpoint  # noqa: F401  (the fixture: a one-step stage-1 checkpoint on ReopenDrawer-v1)

REPO = Path(__file__).resolve().parents[1]
TASK = "ReopenDrawer-v1"
EPISODES = 3
SEEDS = [1_000_000 + i for i in range(EPISODES)]


def eval_argv(checkpoint: Path, out: Path, *more: str) -> list[str]:
    """Three one-keyframe episodes, the first two in the gallery, the first filmed."""
    return [f"checkpoint={checkpoint}", f"tasks={TASK}", f"episodes={EPISODES}", "max_keyframes=1", "video_episodes=1",
            f"out={out}", *more]


def episode_results(setting: Path) -> dict[str, dict]:
    """Each committed record's ``result`` (its wall time left out) by file name."""
    return {p.name: {k: v for k, v in json.loads(p.read_text())["result"].items() if k != "seconds"}
            for p in sorted((setting / TASK).glob("seed_*.json"))}


def summary(setting: Path, name: str = "results.json") -> dict:
    """The results file, its episodes' wall times left out."""
    report = json.loads((setting / name).read_text())
    report["episodes"] = {task: [{k: v for k, v in row.items() if k != "seconds"} for row in rows]
                          for task, rows in report["episodes"].items()}
    return report


def files(setting: Path) -> list[str]:
    return sorted(str(p.relative_to(setting)) for p in setting.rglob("*") if p.is_file())


@pytest.fixture
def episodes_run(monkeypatch) -> list[int]:
    """The seeds of the episodes this process runs from now on (``EpisodeRunner.run``), in order."""
    ran: list[int] = []
    run = EpisodeRunner.run

    def counted(self, job):
        ran.append(job.seed)
        return run(self, job)

    monkeypatch.setattr(EpisodeRunner, "run", counted)
    return ran


@pytest.fixture(scope="module")
def serial(checkpoint, tmp_path_factory) -> Path:  # noqa: F811
    """The reference: every seed in one process -> its ``<out>/none``."""
    out = tmp_path_factory.mktemp("serial")
    assert eval_cli.main(eval_argv(checkpoint, out)) == 0
    return out / "none"


def test_workers_commit_what_one_process_does(checkpoint, serial, tmp_path):  # noqa: F811
    out = tmp_path / "eval"
    assert eval_cli.main(eval_argv(checkpoint, out, "workers=2")) == 0
    parallel = out / "none"
    assert list(episode_results(serial)) == [f"seed_{seed:07d}.json" for seed in SEEDS]
    assert episode_results(parallel) == episode_results(serial)
    assert summary(parallel) == summary(serial)
    # each worker wrote the strips and the video of its episodes; the main process the gallery
    assert files(parallel) == files(serial) == sorted(
        ["results.json", "results.md", f"gallery_{TASK}.png", f"{TASK}/seed_1000000.mp4",
         *(f"{TASK}/seed_{seed:07d}.strip.png" for seed in SEEDS[:2]),
         *(f"{TASK}/seed_{seed:07d}.json" for seed in SEEDS)])


def test_a_killed_evaluation_resumes_without_running_committed_episodes(checkpoint, serial, tmp_path,  # noqa: F811
                                                                         episodes_run):
    out = tmp_path / "eval"
    task_dir = out / "none" / TASK
    log = tmp_path / "eval.log"
    with log.open("w") as stderr:  # its own process group: the kill takes its workers too
        process = subprocess.Popen([sys.executable, "-m", "eval", *eval_argv(checkpoint, out, "workers=2")],
                                   cwd=REPO, stdout=subprocess.DEVNULL, stderr=stderr, preexec_fn=os.setpgrp,
                                   env={**os.environ, "OMP_NUM_THREADS": "1"})
        try:
            deadline = time.monotonic() + 1800  # a few seconds on an idle machine; this only ends a hang
            while not any(task_dir.glob("seed_*.json")):
                assert process.poll() is None, log.read_text()
                assert time.monotonic() < deadline, "no episode committed in 1800 s"
                time.sleep(0.02)
        finally:
            with contextlib.suppress(ProcessLookupError):  # gone already when it failed
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    committed = {p.name: p.stat().st_mtime_ns for p in task_dir.glob("seed_*.json")}
    assert 0 < len(committed) < EPISODES
    assert not (out / "none/results.json").exists()
    assert eval_cli.main(eval_argv(checkpoint, out)) == 0
    assert sorted(f"seed_{seed:07d}.json" for seed in episodes_run) == sorted(
        set(episode_results(serial)) - set(committed))
    assert {name: (task_dir / name).stat().st_mtime_ns for name in committed} == committed
    assert episode_results(out / "none") == episode_results(serial)
    assert summary(out / "none") == summary(serial)


def test_shards_copied_together_are_the_whole_evaluation(checkpoint, serial, tmp_path, episodes_run):  # noqa: F811
    merged = tmp_path / "merged"
    for k in (0, 1):
        out = tmp_path / f"shard_{k}"
        assert eval_cli.main(eval_argv(checkpoint, out, f"shard={k}/2")) == 0
        setting = out / "none"
        assert not (setting / "results.json").exists() and not (setting / "results.md").exists()
        assert not (setting / f"gallery_{TASK}.png").exists()
        part = summary(setting, f"results_shard_{k}_of_2.json")
        assert part["shard"] == {"index": k, "count": 2, "episodes": EPISODES}
        assert [row["seed"] for row in part["episodes"][TASK]] == SEEDS[k::2]
        shutil.copytree(out, merged, dirs_exist_ok=True)
    assert sorted(episodes_run) == SEEDS
    episodes_run.clear()
    # the records name the checkpoint by its content: a copy of it elsewhere is the same checkpoint
    elsewhere = tmp_path / "elsewhere" / "last.pt"
    elsewhere.parent.mkdir()
    shutil.copy(checkpoint, elsewhere)
    assert eval_cli.main(eval_argv(elsewhere, merged)) == 0
    assert episodes_run == []
    whole = summary(merged / "none")
    assert whole["checkpoint"]["sha256"] and "path" not in whole["checkpoint"]
    assert whole == summary(serial)
    assert (merged / "none/results.md").read_text() == (serial / "results.md").read_text()
    assert (merged / f"none/gallery_{TASK}.png").stat().st_size > 0


@pytest.mark.parametrize("text", ["8/8", "a/b", "0/0", "3", "-1/2", "1/2/3", "2/"])
def test_the_shard_parser_names_the_bad_value_and_the_form(text):
    with pytest.raises(InputError) as info:
        parse_shard(text)
    assert str(info.value) == f"shard={text!r}: expected {SHARD_FORM}"
    assert SHARD_FORM == "K/N with 0 <= K < N (K the 0-based shard index, N the number of shards), e.g. 0/4"
    assert parse_shard("2/8") == (2, 8) and parse_shard("0/1") == (0, 1) and parse_shard(None) is None


def test_eval_answers_a_bad_shard_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        eval_cli.main(["checkpoint=random", f"tasks={TASK}", f"out={tmp_path / 'out'}", "shard=8/8"])
    assert info.value.code == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        f"python -m eval: error: shard='8/8': expected {SHARD_FORM}"]
    assert not (tmp_path / "out").exists()


def test_generate_answers_a_bad_shard_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        generate_main([f"tasks={TASK}", f"out={tmp_path / 'out'}", "shard=8/8"])
    assert info.value.code == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "python -m tasks.generate: error: shard='8/8': expected K/N with 0 <= K < N (K the 0-based shard index, N "
        "the number of shards), e.g. 0/4"]
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # two more demos generated (about 50 s): make test-slow
def test_generate_shards_copied_together_are_the_unsharded_demos(memorybench_demos, tmp_path):
    """``memorybench_demos`` is the unsharded run: 2 ReopenDrawer-v1 seeds from 0, 64^2 cameras, obs every 20."""
    options = [f"tasks={TASK}", "episodes=2", "obs_every=20", "image_size=64"]
    merged = tmp_path / "merged"
    for k in (0, 1):
        out = tmp_path / f"shard_{k}"
        assert generate_main([*options, f"out={out}", f"shard={k}/2"]) == 0
        assert not (out / TASK / "summary.json").exists()
        part = json.loads((out / TASK / f"summary_shard_{k}_of_2.json").read_text())
        assert (part["episodes_requested"], part["episodes_succeeded"], part["generated_now"]) == (1, 1, 1)
        assert part["shard"] == {"index": k, "count": 2, "episodes": 2}
        shutil.copytree(out, merged, dirs_exist_ok=True)

    def episodes(root: Path) -> dict[str, str | None]:
        """Episode file names -> the h5's sha256 of the commit record (None for the other files)."""
        return {p.name: json.loads(p.read_text())["sam2act_ms"]["h5_sha256"] if p.suffix == ".json" else None
                for p in sorted((root / TASK / "episodes").iterdir())}

    assert episodes(merged) == episodes(memorybench_demos)
    whole = generate(GenerateConfig(task=TASK, episodes=2, out=str(merged), obs_every=20, image_size=64))
    assert whole["generated_now"] == 0 and whole["reused"] == 2 and "shard" not in whole
    reference = json.loads((memorybench_demos / TASK / "summary.json").read_text())
    same = ("episodes_requested", "episodes_succeeded", "keyframes_mean", "steps_mean", "variations", "failures")
    assert {k: whole[k] for k in same} == {k: reference[k] for k in same}
    assert json.loads((merged / TASK / "summary.json").read_text()) == whole

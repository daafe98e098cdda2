"""tasks.generate input checks and failed-demo bookkeeping (state-only: no rendering)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from sam2act_ms.data.episode_file import episode_paths, iter_episodes
from tasks.solvers import registry
from sam2act_ms.data.seeds import TEST_SEED_START
from tasks.generate import main
from tasks.generation.config import GenerateConfig
from tasks.generation.run import generate

FAILING_TASK = "PushCube-v1"  # a ManiSkill task without a demonstrator of ours


def test_unknown_task_lists_the_registered_tasks(tmp_path, capsys):
    with pytest.raises(ValueError, match=r"'NoSuchTask-v9' is unknown; registered tasks: \[.*'PickCube-v1'"):
        generate(GenerateConfig(task="NoSuchTask-v9", out=str(tmp_path)))
    with pytest.raises(SystemExit) as exit_info:
        main(["tasks=NoSuchTask-v9", f"out={tmp_path}"])
    assert exit_info.value.code == 2
    assert "PickCube-v1" in capsys.readouterr().err
    with pytest.raises(ValueError, match="registered with ManiSkill but has no demonstrator"):
        generate(GenerateConfig(task=FAILING_TASK, out=str(tmp_path)))
    assert not (tmp_path / "NoSuchTask-v9").exists()


def test_bad_ranges_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="straddle TEST_SEED_START=1000000"):
        generate(GenerateConfig(task="PickCube-v1", out=str(tmp_path), seed_start=TEST_SEED_START - 1, episodes=2))
    with pytest.raises(ValueError, match="episodes must be >= 1, got 0"):
        generate(GenerateConfig(task="PickCube-v1", out=str(tmp_path), episodes=0))
    with pytest.raises(ValueError, match="obs_every must be >= 1"):
        generate(GenerateConfig(task="PickCube-v1", out=str(tmp_path), obs_every=0))
    with pytest.raises(ValueError, match="'PickCube-v1' has no variations"):
        generate(GenerateConfig(task="PickCube-v1", out=str(tmp_path), variation=0))


@pytest.fixture
def failing_demonstrator():
    """PushCube-v1 demonstrator: fails on even seeds, crashes on odd ones, after a few steps."""

    def demonstrate(env, seed, variation):
        env.reset(seed=seed)
        for _ in range(3):
            env.step(np.zeros(env.action_space.shape))
        if seed % 2:
            raise RuntimeError("planner exploded")
        if seed == 2:
            env.note_failure("no plan to pose p=[0.1 0.2 0.3]")  # what ScriptedArm.failed reports
        return False

    registry.register_demonstrator(FAILING_TASK)(demonstrate)
    yield demonstrate
    del registry._DEMONSTRATORS[FAILING_TASK]


def test_failed_demos_are_reported_and_not_kept(tmp_path, failing_demonstrator):
    config = GenerateConfig(task=FAILING_TASK, episodes=3, out=str(tmp_path))
    summary = generate(config)
    assert summary["episodes_succeeded"] == 0 and summary["success_rate"] == 0.0
    reasons = {f["seed"]: f["reason"] for f in summary["failures"]}
    assert reasons[0].startswith("demonstrator returned False after 3 steps; end flags {")
    assert "'success': False" in reasons[0]
    assert reasons[1] == "demonstrator raised RuntimeError: planner exploded"
    assert reasons[2] == "planning failed at step 3: no plan to pose p=[0.1 0.2 0.3]"
    task_dir = tmp_path / FAILING_TASK
    assert json.loads((task_dir / "summary.json").read_text())["failures"] == summary["failures"]
    for seed in (0, 1):
        paths = episode_paths(task_dir, seed)
        assert paths["failed"].exists() and not paths["h5"].exists() and not paths["json"].exists()
    assert list(iter_episodes(task_dir)) == []

    assert generate(config)["generated_now"] == 0  # a failure is a result, kept on a re-run ...
    retried = generate(GenerateConfig(task=FAILING_TASK, episodes=2, out=str(tmp_path), retry_failed=True))
    assert retried["retried_failed"] == 2 and retried["generated_now"] == 2  # ... unless asked to retry


def test_claimed_success_needs_the_env_to_agree(tmp_path):
    def claims_success(env, seed, variation):
        env.reset(seed=seed)
        env.step(np.zeros(env.action_space.shape))
        return True

    registry.register_demonstrator(FAILING_TASK)(claims_success)
    try:
        summary = generate(GenerateConfig(task=FAILING_TASK, episodes=1, out=str(tmp_path)))
    finally:
        del registry._DEMONSTRATORS[FAILING_TASK]
    assert summary["episodes_succeeded"] == 0
    assert "final success flag is False" in summary["failures"][0]["reason"]

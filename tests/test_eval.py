"""Closed-loop evaluation: the keyframe executor solves the tasks when fed the demo keyframes, the policy is reset
per episode, and `python -m eval` writes resumable per-episode records, tables and galleries."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

import eval.__main__ as eval_cli
from eval.closed_loop import evaluate
from eval.rollout import Rollout
from sam2act_ms.models.checkpoint import load_policy
from sam2act_ms.data.episode_file import iter_episodes
from sam2act_ms.models.config import ProprioConfig
from sam2act_ms.models.inputs import make_proprio
from sam2act_ms.models.protocol import KeyframePrediction
from sam2act_ms.models.sam2act_plus import SAM2ActPlus
from trainer import stage1_loop as stage1
from trainer.config import DataConfig, OptimConfig, RunConfig

REPO = Path(__file__).resolve().parents[1]


class DemoKeyframes:
    """A 'policy' that replays one demo's keyframes: what a perfect SAM2Act would predict (the KeyframePolicy
    Protocol of sam2act_ms.models.protocol)."""

    cfg = None
    has_memory = False

    def __init__(self, episode):
        self.kf = episode.keyframes
        self.resets = 0
        self.fingers: list[np.ndarray] = []  # what the policy's proprio is made from, at each step

    def reset(self, seed: int = 0) -> None:
        self.k = 0
        self.resets += 1

    def clear_memory(self) -> None:
        pass

    def keyframe(self, obs) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        assert obs["sensor_data"]["front"]["rgb"].shape == (1, 64, 64, 3)  # rendered at the demos' size
        k = min(self.k, len(self.kf) - 1)
        self.k += 1
        self.fingers.append(obs["agent"]["qpos"][0, 7:9].cpu().numpy())
        pose = torch.from_numpy(self.kf.tcp_pose[k:k + 1])
        return (pose[:, :3], pose[:, 3:], torch.tensor([bool(self.kf.gripper_open[k])]),
                torch.tensor([bool(self.kf.ignore_collision[k])]))

    def predict_keyframe(self, obs, instruction) -> KeyframePrediction:
        position, quaternion, gripper_open, ignore = self.keyframe(obs)
        return KeyframePrediction(position, quaternion, gripper_open, ignore, torch.full((1, 3), float("nan")))


@pytest.mark.parametrize("task", ["ReopenDrawer-v1", "PutBlockBack-v1"])
def test_demo_keyframes_executed_closed_loop_solve_the_task(memorybench_demos, task):
    episode = next(iter_episodes(memorybench_demos / task, load_observations=False))
    oracle = DemoKeyframes(episode)
    rollout = Rollout(task, image_size=64)
    frames = []
    result = rollout.run(oracle, episode.seed, max_keyframes=25, frames=frames)
    rollout.close()
    assert result.success and result.planning_failures == 0, result
    assert result.keyframes == len(episode.keyframes) and oracle.resets == 1
    assert result.variation == episode.meta["variation"]
    assert len(frames) == result.keyframes + 1
    # The record traces every step: the predicted pose, and the TCP pose the arm got to (the planner lands on it).
    assert len(result.steps) == result.keyframes
    predicted = np.array([s["position"] for s in result.steps])
    reached = np.array([s["reached_tcp_pose"] for s in result.steps])
    np.testing.assert_allclose(predicted, episode.keyframes.tcp_pose[:, :3], atol=1e-4)
    assert np.linalg.norm(reached[:, :3] - predicted, axis=1).max() < 0.005  # contacts (drawer, button) push back
    assert all(s["planned"] and s["coarse_position"] is None for s in result.steps)
    # The executor observes after the gripper has acted; training saw the chain states (state 0, then every
    # keyframe but the last): the fingers, hence the proprio, must be the same there.
    chain = np.r_[0, episode.keyframes.index[:-1]]
    trained = episode.trajectory.qpos[chain, 7:9]
    executed = np.stack(oracle.fingers)
    np.testing.assert_allclose(executed, trained, atol=0.003)
    open_now = lambda fingers: make_proprio(torch.as_tensor(fingers), 0, ProprioConfig())[:, 0]  # noqa: E731
    assert torch.equal(open_now(executed), open_now(trained))
    # The record holds the robot each prediction was made from: the demo's, configuration and all (both end every
    # motion in its pose's canonical configuration; where a contact pushes back, within 1e-2 rad).
    np.testing.assert_allclose(np.array([s["fingers"] for s in result.steps]), executed, atol=1e-5)
    np.testing.assert_allclose(np.array([s["joints"] for s in result.steps]), episode.trajectory.qpos[chain, :7],
                               atol=1e-2)
    assert [s["cue_seen"] for s in result.steps] == list(episode.trajectory.info["button_pressed"][chain])
    assert result.closed_loop_decision["outcome"] == "right", result.closed_loop_decision


class _Task:
    """The two things ``closed_loop_decision`` reads of a task: its variation and its decision targets."""

    def __init__(self, variation: int):
        self.variation = torch.tensor([variation])

    def decision_targets(self) -> torch.Tensor:  # (1, V=2, K=2, 3): a hover and a grasp over two places
        return torch.tensor([[[[0.0, 0.0, 0.1], [0.0, 0.0, 0.0]], [[0.0, 0.3, 0.1], [0.0, 0.3, 0.0]]]])


def _step(position, cue_seen: bool) -> dict:
    return {"position": list(position), "cue_seen": cue_seen}


def test_the_closed_loop_decision_is_the_first_post_cue_target_near_a_variation():
    from eval.rollout import closed_loop_decision

    trace = [_step((0.0, 0.3, 0.1), False),  # before the cue: not a decision, even at a target
             _step((0.0, 0.15, 0.2), True),  # after it, but between the places: not yet
             _step((0.01, 0.31, 0.09), True),  # the decision: place 1
             _step((0.0, 0.0, 0.0), True)]
    assert closed_loop_decision(_Task(1), trace)["outcome"] == "right"
    wrong = closed_loop_decision(_Task(0), trace)
    assert wrong == {"outcome": "wrong", "step": 3, "chosen": 1, "distance_m": 0.0173}
    assert closed_loop_decision(_Task(0), trace[:2])["outcome"] == "never reached"


def test_a_policy_that_stays_put_fails(memorybench_demos):
    class Stay(DemoKeyframes):
        def keyframe(self, obs):
            p, q, g, c = super().keyframe(obs)
            first = torch.from_numpy(self.kf.tcp_pose[:1])
            return first[:, :3], first[:, 3:], torch.tensor([True]), c

    episode = next(iter_episodes(memorybench_demos / "ReopenDrawer-v1", load_observations=False))
    rollout = Rollout("ReopenDrawer-v1", image_size=64)
    result = rollout.run(Stay(episode), episode.seed, max_keyframes=3)
    rollout.close()
    assert not result.success and result.keyframes == 3


@pytest.fixture(scope="module")
def checkpoint(memorybench_demos, tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("eval_ckpt") / "stage1"
    stage1.train(stage1.Stage1Config(
        model=str(REPO / "configs/model/sam2act_cpu.yaml"), batch_size=2,
        data=DataConfig(demos=str(memorybench_demos), tasks=["ReopenDrawer-v1"],
                        replay=str(run_dir.parent / "replay"), starts_every=20),
        optim=OptimConfig(warmup_steps=1),
        run=RunConfig(dir=str(run_dir), steps=1, image_every=0, device="cpu")))
    return run_dir / "checkpoints/last.pt"


def test_eval_cli_writes_results_and_resumes(checkpoint, tmp_path, capsys):
    out = tmp_path / "eval"
    argv = [f"checkpoint={checkpoint}", "episodes=2", "max_keyframes=2", f"out={out}"]
    assert eval_cli.main(argv) == 0
    assert "| ReopenDrawer-v1 | 2 |" in capsys.readouterr().out
    report = json.loads((out / "none/results.json").read_text())
    assert report["setting"] == "none" and report["checkpoint"]["stage"] == "stage1"
    summary = report["tasks"]["ReopenDrawer-v1"]  # the trained-on tasks are the default
    assert summary["episodes"] == 2 and 0.0 <= summary["success_rate"] <= 1.0
    assert [row["seed"] for row in report["episodes"]["ReopenDrawer-v1"]] == [1_000_000, 1_000_001]
    assert (out / "none/gallery_ReopenDrawer-v1.png").stat().st_size > 0
    assert (out / "none/results.md").read_text().startswith("Setting `none`")
    records = sorted((out / "none/ReopenDrawer-v1").glob("seed_*.json"))
    result = json.loads(records[0].read_text())["result"]  # the per-seed record has the trace, results.json not
    assert len(result["steps"]) == result["keyframes"] and "steps" not in report["episodes"]["ReopenDrawer-v1"][0]
    assert all(len(s["coarse_position"]) == 3 and len(s["quaternion"]) == 4 for s in result["steps"])
    stamps = [p.stat().st_mtime_ns for p in records]
    assert eval_cli.main(argv) == 0  # every episode is committed: nothing runs again
    assert [p.stat().st_mtime_ns for p in records] == stamps


def test_eval_under_a_perturbation_feeds_the_colosseum_table(checkpoint, tmp_path, capsys):
    from eval.colosseum import main as colosseum_main
    from eval.colosseum_table import collect_eval_results

    out = tmp_path / "eval"
    for setting in ([], ["perturbation=light_color"]):
        eval_cli.main([f"checkpoint={checkpoint}", "episodes=1", "max_keyframes=1", f"out={out}", *setting])
    report = json.loads((out / "light_color/results.json").read_text())
    assert report["setting"] == "light_color" and report["tasks"]["ReopenDrawer-v1"]["episodes"] == 1
    assert collect_eval_results(out) == {"ReopenDrawer-v1": {"none": 0.0, "light_color": 0.0}}
    capsys.readouterr()
    colosseum_main([f"results={out}"])
    assert "| light_color |" in capsys.readouterr().out


def test_stage2_checkpoint_loads_as_sam2act_plus_and_bad_input_is_named(checkpoint, memorybench_demos, tmp_path):
    from trainer import stage2_loop as stage2

    run_dir = tmp_path / "stage2"
    stage2.train(stage2.Stage2Config(
        model=str(REPO / "configs/model/sam2act_plus_cpu.yaml"), init=str(checkpoint), window=2,
        data=DataConfig(demos=str(memorybench_demos), tasks=["ReopenDrawer-v1"],
                        replay=str(checkpoint.parents[2] / "replay"), starts_every=20),
        optim=OptimConfig(warmup_steps=1), run=RunConfig(dir=str(run_dir), steps=1, image_every=0, device="cpu")))
    policy, info = load_policy(str(run_dir / "checkpoints/last.pt"), torch.device("cpu"))
    assert isinstance(policy, SAM2ActPlus) and info["stage"] == "stage2" and not policy.training
    assert info["data"]["image_size"] == 64 and info["data"]["tasks"] == ["ReopenDrawer-v1"]
    # the library's own checks (the command line's one-line errors: tests/test_cli_errors.py)
    with pytest.raises(ValueError, match="unknown perturbation\\(s\\) \\['fog'\\]"):
        evaluate(str(checkpoint), None, 1, 1_000_000, 1, ["fog"], str(tmp_path))
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        evaluate(str(tmp_path / "nope.pt"), None, 1, 1_000_000, 1, None, str(tmp_path))

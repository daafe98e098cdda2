"""End-to-end demo generation on ManiSkill's PickCube-v1: record, label, render, store, resume, repair, MCAP."""
from __future__ import annotations

import json
import shutil
from types import SimpleNamespace

import cv2
import h5py
import numpy as np
import pytest

from sam2act_ms.data.episode_file import (
    CorruptEpisodeError,
    episode_paths,
    episode_status,
    iter_episodes,
    load_episode,
)
from sam2act_ms.data.mcap_episode import read_episode_mcap
from tasks.solvers.registry import get_demonstrator
from tasks.recording.recorder import MAX_DEMO_STEPS
from tasks.recording.render import StateRestoreError
from tasks.generation.config import GenerateConfig
from tasks.generation.episode import EpisodeGenerator
from tasks.generation.run import generate

pytestmark = pytest.mark.render

TASK = "PickCube-v1"
SEEDS = (0, 1)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos")
    config = GenerateConfig(task=TASK, episodes=len(SEEDS), out=str(out), seed_start=SEEDS[0], mcap=True)
    generator = EpisodeGenerator(config)
    summary = generate(config, generator)
    return SimpleNamespace(config=config, generator=generator, summary=summary, task_dir=out / TASK)


def test_generation_commits_labelled_episodes(run):
    summary = json.loads((run.task_dir / "summary.json").read_text())
    assert summary["task"] == TASK and summary["episodes_requested"] == 2
    assert summary["episodes_succeeded"] == 2 and summary["success_rate"] == 1.0
    assert summary["keyframes_mean"] >= 3 and summary["seconds"] > 0
    episodes = list(iter_episodes(run.task_dir))
    # The slowest seeds, slowest first, with the seconds each episode's record holds.
    recorded = {e.seed: e.meta["generation_seconds"] for e in episodes}
    assert [r["seed"] for r in summary["slowest"]] == sorted(recorded, key=lambda s: -recorded[s])
    assert [r["seconds"] for r in summary["slowest"]] == sorted(recorded.values(), reverse=True)
    assert [e.seed for e in episodes] == list(SEEDS)
    for ep in episodes:
        traj, kf = ep.trajectory, ep.keyframes
        assert set(range(0, traj.num_steps + 1, 10)) | set(kf.index.tolist()) == set(ep.frame_index.tolist())
        # PickCube demo: reach above (open), grasp (the close toggle), carry to the goal (the end).
        assert kf.gripper_open.tolist()[:2] == [True, False] and kf.index[-1] == traj.num_steps
        np.testing.assert_array_equal(kf.target_pose[:-1], kf.tcp_pose[1:])
        np.testing.assert_array_equal(kf.ignore_collision, traj.ignore_collision[kf.index - 1])
        for j, t in enumerate(kf.index):
            obs = ep.observation(int(t))
            np.testing.assert_allclose(obs["extra"]["tcp_pose"], kf.tcp_pose[j], atol=1e-5)
            np.testing.assert_allclose(obs["agent"]["qpos"], kf.qpos[j], atol=1e-5)
            cam = obs["sensor_data"]["base_camera"]
            assert cam["rgb"].shape == (128, 128, 3) and cam["rgb"].dtype == np.uint8
            assert cam["depth"].shape == (128, 128, 1) and cam["depth"].dtype == np.int16
            assert (cam["depth"] > 0).mean() > 0.5  # the table fills most of the view
            params = obs["sensor_param"]["base_camera"]
            assert params["intrinsic_cv"].shape == (3, 3) and params["extrinsic_cv"].shape == (3, 4)
        assert ep.next_keyframe(0) == 0 and ep.next_keyframe(int(kf.index[0])) == 1
        assert ep.next_keyframe(traj.num_steps) is None
        with pytest.raises(KeyError, match="was not rendered"):
            ep.observation(int(kf.index[0]) + 1 if kf.index[0] % 10 != 9 else int(kf.index[0]) + 2)


def test_stored_actions_replay_to_the_stored_states(run):
    """The h5 is a ManiSkill trajectory: reset(**reset_kwargs) + the actions reproduce env_states."""
    paths = episode_paths(run.task_dir, SEEDS[1])
    record = json.loads(paths["json"].read_text())
    assert record["env_info"]["env_id"] == TASK
    episode = record["episodes"][0]
    with h5py.File(paths["h5"], "r") as f:
        group = f[f"traj_{episode['episode_id']}"]
        actions = group["actions"][()]
        final = {name: group[f"env_states/{name}"][-1] for name in ("actors/cube", "articulations/panda")}
        assert len(group["env_states/actors/cube"]) == len(actions) + 1 == episode["elapsed_steps"] + 1
    env = run.generator.recorder
    env.reset(**episode["reset_kwargs"])
    for action in actions:
        env.step(action)
    state = env.unwrapped.get_state_dict()
    for name, recorded in final.items():
        group, key = name.split("/")
        np.testing.assert_array_equal(state[group][key][0].numpy(), recorded)


def test_same_seed_gives_identical_actions_and_states(run):
    stored = load_episode(episode_paths(run.task_dir, SEEDS[0])["json"], load_observations=False).trajectory
    demonstrator = get_demonstrator(TASK)
    recorder = run.generator.recorder
    assert demonstrator(recorder, SEEDS[1], None)  # a different episode first: envs are reused across seeds
    assert demonstrator(recorder, SEEDS[0], None)
    again = recorder.trajectory()
    np.testing.assert_array_equal(again.actions, stored.actions)
    for group in ("actors", "articulations"):
        for name, states in stored.env_states[group].items():
            np.testing.assert_array_equal(again.env_states[group][name], states)


def test_rerun_skips_completed_episodes(run):
    files = sorted((run.task_dir / "episodes").iterdir())
    mtimes = [p.stat().st_mtime_ns for p in files]
    summary = generate(run.config)  # no generator: a complete range must not even build the envs
    assert summary["generated_now"] == 0 and summary["reused"] == 2 and summary["episodes_succeeded"] == 2
    assert [p.stat().st_mtime_ns for p in sorted((run.task_dir / "episodes").iterdir())] == mtimes


def test_episodes_recorded_by_other_demonstrator_code_are_generated_again(run, capsys):
    """Demos recorded before a change to the demonstrator, its task or the planner are not reused: an episode
    whose record names another ``demonstrator_version`` is generated again (and then reused)."""
    for seed in SEEDS:
        json_path = episode_paths(run.task_dir, seed)["json"]
        record = json.loads(json_path.read_text())
        assert record["sam2act_ms"]["demonstrator_version"] == run.generator.version
        record["sam2act_ms"]["demonstrator_version"] = "0000000000000000"  # what older code wrote
        json_path.write_text(json.dumps(record))
    summary = generate(run.config, run.generator)
    assert summary["regenerated_stale"] == 2 and summary["generated_now"] == 2 and summary["episodes_succeeded"] == 2
    assert "2 episode(s)" in capsys.readouterr().err
    again = generate(run.config, run.generator)
    assert again["generated_now"] == 0 and again["reused"] == 2


def test_corrupt_and_partial_episodes_are_detected_and_regenerated(run, tmp_path):
    before = {s: load_episode(episode_paths(run.task_dir, s)["json"]) for s in SEEDS}
    truncated, uncommitted = (episode_paths(run.task_dir, s) for s in SEEDS)
    data = truncated["h5"].read_bytes()
    truncated["h5"].write_bytes(data[: len(data) // 2])  # a torn write under the final name
    uncommitted["json"].unlink()  # killed between the h5 rename and the commit record

    assert episode_status(run.task_dir, SEEDS[0])[0] == "corrupt"
    assert episode_status(run.task_dir, SEEDS[1])[0] == "corrupt"
    with pytest.raises(CorruptEpisodeError, match="sha256"):
        load_episode(truncated["json"])
    with pytest.raises(CorruptEpisodeError):
        list(iter_episodes(run.task_dir))

    garbage_dir = tmp_path / TASK
    shutil.copytree(run.task_dir, garbage_dir)
    episode_paths(garbage_dir, SEEDS[0])["json"].write_text("{not json")
    assert episode_status(garbage_dir, SEEDS[0])[0] == "corrupt"

    summary = generate(run.config, run.generator)
    assert summary["regenerated_corrupt"] == 2 and summary["generated_now"] == 2
    assert summary["episodes_succeeded"] == 2
    for seed in SEEDS:
        after = load_episode(episode_paths(run.task_dir, seed)["json"])
        np.testing.assert_array_equal(after.trajectory.actions, before[seed].trajectory.actions)
        np.testing.assert_array_equal(after.keyframes.index, before[seed].keyframes.index)
        np.testing.assert_array_equal(
            after.observations["sensor_data"]["base_camera"]["rgb"],
            before[seed].observations["sensor_data"]["base_camera"]["rgb"],
        )


def test_renderer_rejects_a_state_that_does_not_restore(run, monkeypatch):
    traj = load_episode(episode_paths(run.task_dir, SEEDS[0])["json"], load_observations=False).trajectory
    base = run.generator.renderer.env.unwrapped
    original = base.set_state_dict

    def forgets_the_cube(state, env_idx=None):
        state = {**state, "actors": {k: v for k, v in state["actors"].items() if k != "cube"}}
        original(state, env_idx)

    monkeypatch.setattr(base, "set_state_dict", forgets_the_cube)
    moved = int(traj.num_steps)  # the cube is at the goal by then, far from its reset pose
    with pytest.raises(StateRestoreError, match="cube"):
        run.generator.renderer.render(traj, np.array([0, moved]))


def test_mcap_round_trip(run):
    episode = load_episode(episode_paths(run.task_dir, SEEDS[0])["json"])
    data = read_episode_mcap(episode_paths(run.task_dir, SEEDS[0])["mcap"])
    meta = data["metadata"]["episode"]
    assert meta["task"] == TASK and meta["seed"] == "0" and meta["success"] == "True"
    schemas = data["schemas"]
    assert schemas["/camera/base_camera/image"] == "foxglove.CompressedImage"
    assert schemas["/camera/base_camera/depth"] == "foxglove.RawImage"
    assert schemas["/joint_states"] == "foxglove.JointStates"
    assert schemas["/tf"] == "foxglove.FrameTransforms"
    messages = data["messages"]
    images = messages["/camera/base_camera/image"]
    assert len(images) == len(episode.frame_index)
    step_ns = 1e9 / episode.trajectory.control_freq
    rgb = episode.observations["sensor_data"]["base_camera"]["rgb"]
    depth = episode.observations["sensor_data"]["base_camera"]["depth"]
    for i, (time_ns, image) in enumerate(images):
        assert image.format == "jpeg" and round(time_ns / step_ns) == episode.frame_index[i]
        decoded = cv2.cvtColor(cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        assert np.abs(decoded.astype(int) - rgb[i].astype(int)).mean() < 6
    raw = messages["/camera/base_camera/depth"][3][1]
    np.testing.assert_array_equal(np.frombuffer(raw.data, np.uint16).reshape(raw.height, raw.width), depth[3][..., 0])
    joints = messages["/joint_states"]
    assert len(joints) == episode.trajectory.num_steps + 1
    assert joints[-1][1].joints[0].name == "panda_joint1"
    assert joints[-1][1].joints[3].position == pytest.approx(float(episode.trajectory.qpos[-1, 3]))
    keyframes = messages["/keyframe"]
    assert [m["step"] for _, m in keyframes] == episode.keyframes.index.tolist()
    np.testing.assert_allclose([m["target_pose"] for _, m in keyframes], episode.keyframes.target_pose, atol=1e-6)
    assert len(messages["/action"]) == episode.trajectory.num_steps


@pytest.mark.slow
def test_parallel_workers_match_a_single_process_run(run, tmp_path):
    summary = generate(GenerateConfig(task=TASK, episodes=len(SEEDS), out=str(tmp_path), seed_start=SEEDS[0], workers=2))
    assert summary["episodes_succeeded"] == len(SEEDS)
    for seed in SEEDS:
        parallel = load_episode(episode_paths(tmp_path / TASK, seed)["json"])
        single = load_episode(episode_paths(run.task_dir, seed)["json"])
        np.testing.assert_array_equal(parallel.trajectory.actions, single.trajectory.actions)
        np.testing.assert_array_equal(parallel.keyframes.index, single.keyframes.index)
        np.testing.assert_array_equal(
            parallel.observations["sensor_data"]["base_camera"]["depth"],
            single.observations["sensor_data"]["base_camera"]["depth"],
        )


def test_a_demo_past_its_step_budget_is_a_failed_seed_with_the_reason(tmp_path):
    """One seed whose motions do not converge must not stall a run: the recorder stops the demonstrator at its
    step budget, and the seed is recorded as failed, saying so."""
    config = GenerateConfig(task=TASK, episodes=1, out=str(tmp_path), seed_start=SEEDS[0])
    generator = EpisodeGenerator(config)
    assert generator.recorder.max_steps == MAX_DEMO_STEPS
    generator.recorder.max_steps = 10  # a PickCube demo takes about a hundred
    summary = generate(config, generator)
    assert summary["episodes_succeeded"] == 0
    status, reason = episode_status(tmp_path / TASK, SEEDS[0])
    assert status == "failed" and "budget of 10 control steps" in reason, reason
    assert [(r["seed"], r["status"]) for r in summary["slowest"]] == [(SEEDS[0], "failed")]  # failed seeds timed too


def test_a_motion_longer_than_the_limits_is_not_planned(run, monkeypatch):
    """A screw walk that crawls (near a singularity) or a motion that would take too long counts as unplannable,
    so the demonstrator tries its next candidate or fails the seed, in bounded time."""
    from tasks import planner

    env = run.generator.recorder
    env.reset(seed=SEEDS[0])
    arm = planner.ScriptedArm(env)
    goal = arm.top_down_pose(env.unwrapped.agent.tcp.pose.p[0].cpu().numpy() + [0.05, 0.0, -0.05])
    assert len(arm.plan(goal)["position"]) > 2
    with monkeypatch.context() as patch:
        patch.setattr(planner, "MAX_MOTION_STEPS", 2)
        with pytest.raises(planner.PlanningFailed, match="within 2 control steps"):
            arm.plan(goal)
    with monkeypatch.context() as patch:  # the screw walk itself stopped (its collision checks counted)
        patch.setattr(planner, "MAX_SCREW_WAYPOINTS", 0)
        with pytest.raises(planner.PlanningFailed):
            arm.plan(goal)
    assert len(arm.plan(goal)["position"]) > 2  # the planning world is mplib's own again

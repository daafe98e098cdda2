"""Keyframe replay built from real MemoryBench demos: layout, labels, windows, seeding, rebuild rules."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from sam2act_ms.data.episode_file import iter_episodes
from sam2act_ms.data.replay import RECORD_NAME, build_replay
from sam2act_ms.data.replay_buffers import KeyframeReplay

CAMERAS = ["front", "left_shoulder", "right_shoulder", "wrist"]
TASKS = ["ReopenDrawer-v1", "PutBlockBack-v1"]


@pytest.fixture(scope="module")
def replay(memorybench_demos, tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "replay"
    build_replay([memorybench_demos / t for t in TASKS], out, CAMERAS, starts_every=20, progress=False)
    return KeyframeReplay(out)


def all_episodes(demos):
    return [ep for t in TASKS for ep in iter_episodes(demos / t)]


def test_chains_come_first_and_hold_each_episode_in_keyframe_order(replay, memorybench_demos):
    episodes = all_episodes(memorybench_demos)
    td = replay.transitions
    assert replay.chain_lengths() == [len(ep.keyframes) for ep in episodes]
    at = 0
    for episode_id, ep in enumerate(episodes):
        kf = ep.keyframes
        rows = slice(at, at + len(kf))
        np.testing.assert_array_equal(td["frame"][rows].numpy(), np.r_[0, kf.index[:-1]])
        assert (td["episode"][rows] == episode_id).all() and (td["seed"][rows] == ep.seed).all()
        # the label of every chain step is the next keyframe: pose, gripper, collision flag
        np.testing.assert_allclose(td["target_pos"][rows].numpy(), kf.tcp_pose[:, :3])
        np.testing.assert_allclose(td["target_quat"][rows].numpy(), kf.tcp_pose[:, 3:])
        np.testing.assert_array_equal(td["gripper_open"][rows].numpy(), kf.gripper_open)
        np.testing.assert_array_equal(td["ignore_collision"][rows].numpy(), kf.ignore_collision)
        np.testing.assert_array_equal(td["keyframe"][rows].numpy(), np.arange(len(kf)))
        # the stored observation is the rendered one of that state
        for row, frame in zip(range(rows.start, rows.stop), td["frame"][rows].tolist()):
            obs = ep.observation(frame)
            np.testing.assert_array_equal(td["obs", "sensor_data", "wrist", "rgb"][row].numpy(),
                                          obs["sensor_data"]["wrist"]["rgb"])
            np.testing.assert_array_equal(td["obs", "agent", "qpos"][row].numpy(), obs["agent"]["qpos"])
        at += len(kf)
    assert at == replay.record["num_chain"]


def test_dense_starts_are_labelled_with_the_following_keyframe(replay, memorybench_demos):
    episodes = all_episodes(memorybench_demos)
    starts = replay.transitions[replay.record["num_chain"]:]
    assert len(starts) > 0
    for row in range(len(starts)):
        ep = episodes[int(starts["episode"][row])]
        frame = int(starts["frame"][row])
        assert frame % 20 == 0 and frame not in ep.keyframes.index and 0 < frame < ep.keyframes.index[-1]
        nxt = ep.next_keyframe(frame)
        assert int(starts["keyframe"][row]) == nxt
        np.testing.assert_allclose(starts["target_pos"][row].numpy(), ep.keyframes.tcp_pose[nxt, :3])
    expected = sum(int(((ep.frame_index % 20 == 0) & (ep.frame_index > 0) & (ep.frame_index < ep.keyframes.index[-1])
                        & ~np.isin(ep.frame_index, ep.keyframes.index)).sum()) for ep in episodes)
    assert len(starts) == expected


def test_windows_are_consecutive_keyframes_of_one_episode(replay):
    lengths = replay.chain_lengths()
    window = min(lengths)
    buffer = replay.window_buffer(window, 3, torch.Generator().manual_seed(0))
    chain_starts = np.cumsum([0] + lengths[:-1])
    for _ in range(10):
        sample = buffer.sample().reshape(3, window)
        for w in range(3):
            episode = int(sample["episode"][w, 0])
            assert (sample["episode"][w] == episode).all()
            index = sample["index"][w].numpy()
            np.testing.assert_array_equal(np.diff(index), 1)  # consecutive chain rows...
            assert chain_starts[episode] <= index[0] and index[-1] < chain_starts[episode] + lengths[episode]
            np.testing.assert_array_equal(np.diff(sample["keyframe"][w].numpy()), 1)  # ...= consecutive keyframes


def test_sampling_is_reproducible_per_generator_seed(replay):
    def draws(seed: int) -> list[list[int]]:
        buffer = replay.transition_buffer(8, torch.Generator().manual_seed(seed))
        return [buffer.sample()["index"].tolist() for _ in range(3)]

    assert draws(3) == draws(3)
    assert draws(3) != draws(4)


def test_batches_hold_the_configured_chain_share_with_tasks_drawn_uniformly(replay):
    """Evaluation observes keyframe states only: chains get ``chain_fraction`` of each task's draws, and the two
    tasks (2 ReopenDrawer episodes, 1 PutBlockBack) are drawn equally often."""
    in_chain = torch.arange(len(replay)) < replay.record["num_chain"]
    stored = in_chain.float().mean().item()
    sample = replay.transition_buffer(8000, torch.Generator().manual_seed(0), chain_fraction=0.75).sample()
    index = sample["index"]
    assert abs(in_chain[index].float().mean().item() - 0.75) < 0.02, stored
    assert abs((sample["task"] == 0).float().mean().item() - 0.5) < 0.02
    for task in (0, 1):
        of_task = sample["task"] == task
        assert abs(in_chain[index[of_task]].float().mean().item() - 0.75) < 0.03
    plain = replay.transition_buffer(8000, torch.Generator().manual_seed(0), chain_fraction=None,
                                     task_uniform=False).sample()
    assert abs(in_chain[plain["index"]].float().mean().item() - stored) < 0.02  # as stored: chains a minority
    assert stored < 0.5
    with pytest.raises(ValueError, match="chain_fraction must be in"):
        replay.transition_weights(chain_fraction=1.5)


def test_build_reuses_a_matching_replay_and_rebuilds_otherwise(memorybench_demos, tmp_path):
    out = tmp_path / "replay"
    dirs = [memorybench_demos / "ReopenDrawer-v1"]
    build_replay(dirs, out, CAMERAS, starts_every=20, progress=False)
    record = (out / RECORD_NAME).stat().st_mtime_ns
    build_replay(dirs, out, CAMERAS, starts_every=20, progress=False)
    assert (out / RECORD_NAME).stat().st_mtime_ns == record  # same sources: reused
    build_replay(dirs, out, CAMERAS, starts_every=20, max_episodes=1, progress=False)
    assert json.loads((out / RECORD_NAME).read_text())["tasks"][0]["episodes"] == 1  # other sources: rebuilt
    assert len(KeyframeReplay(out).chain_lengths()) == 1


def test_an_unfinished_build_is_never_read(memorybench_demos, tmp_path):
    out = tmp_path / "replay"
    build_replay([memorybench_demos / "ReopenDrawer-v1"], out, CAMERAS, starts_every=20, progress=False)
    (out / RECORD_NAME).unlink()  # as if the build had died before its commit record
    with pytest.raises(FileNotFoundError, match="not a built replay"):
        KeyframeReplay(out)
    build_replay([memorybench_demos / "ReopenDrawer-v1"], out, CAMERAS, starts_every=20, progress=False)
    assert len(KeyframeReplay(out)) > 0


def test_a_killed_builds_folder_is_removed_by_the_next_build(memorybench_demos, tmp_path):
    """SIGKILL leaves a build's ``.<name>.partial-<pid>`` behind; the next build of that replay deletes it, and
    keeps the folder of a build whose process still runs."""
    import subprocess
    import sys

    out = tmp_path / "replay"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    abandoned = tmp_path / f".replay.partial-{int(dead.stdout)}"
    abandoned.mkdir()
    (abandoned / "storage").write_bytes(b"half a replay")
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        running = tmp_path / f".replay.partial-{live.pid}"
        running.mkdir()
        build_replay([memorybench_demos / "ReopenDrawer-v1"], out, CAMERAS, starts_every=20, progress=False)
        assert not abandoned.exists() and running.exists()
    finally:
        live.kill()
    assert len(KeyframeReplay(out)) > 0


def test_bad_settings_are_named(memorybench_demos, tmp_path, replay):
    with pytest.raises(ValueError, match="starts_every=15 must be a multiple of the episode's obs_every=20"):
        build_replay([memorybench_demos / "ReopenDrawer-v1"], tmp_path / "r", CAMERAS, starts_every=15,
                     progress=False)
    with pytest.raises(KeyError, match="cameras \\['base_camera'\\] were not recorded"):
        build_replay([memorybench_demos / "ReopenDrawer-v1"], tmp_path / "r", ["base_camera"], starts_every=20,
                     progress=False)
    with pytest.raises(FileNotFoundError, match="no episodes/ folder"):
        build_replay([tmp_path / "nothing"], tmp_path / "r", CAMERAS, progress=False)
    with pytest.raises(ValueError, match=r"window=99 must be in 1\.\.\d+ "):
        replay.window_buffer(99, 1, torch.Generator())
    assert not any(p.name.startswith(".r.partial") for p in tmp_path.iterdir())
    shutil.rmtree(tmp_path / "r", ignore_errors=True)


def test_a_damaged_episode_is_refused_by_the_build(memorybench_demos, tmp_path):
    from sam2act_ms.data.episode_file import CorruptEpisodeError

    demos = tmp_path / "demos"
    shutil.copytree(memorybench_demos / "ReopenDrawer-v1", demos / "ReopenDrawer-v1")
    with open(demos / "ReopenDrawer-v1/episodes/seed_0000001.h5", "ab") as f:
        f.write(b"\0")  # the h5 no longer matches its commit record
    with pytest.raises(CorruptEpisodeError, match="seed_0000001.h5: size or sha256 differs"):
        build_replay([demos / "ReopenDrawer-v1"], tmp_path / "r", CAMERAS, starts_every=20, progress=False)
    assert not (tmp_path / "r").exists() and not list(tmp_path.glob(".r.partial*"))


def test_the_bench_profiles_whole_training_steps_by_operator(replay):
    """``trainer.bench``'s operator table covers forward, backward and the optimizer, ranked by self CPU time."""
    from pathlib import Path

    from sam2act_ms.models.config import load_model_config
    from trainer.bench import top_operators

    config = load_model_config(Path(__file__).resolve().parents[1] / "configs/model/sam2act_cpu.yaml")
    rows = top_operators(replay, config, batch_size=2, steps=1, top=10_000)
    names, self_ms, shares = [r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows]
    assert self_ms == sorted(self_ms, reverse=True) and min(self_ms) > 0
    assert sum(shares) == pytest.approx(1.0)
    assert any(name.endswith("convolution_backward") for name in names), names[:20]
    assert any(name.startswith("Optimizer.step") for name in names), names[:20]
    assert top_operators(replay, config, batch_size=2, steps=1, top=3)[0][0] in names[:3]


def test_the_bench_times_stage2_windows_with_features_computed_and_kept(replay):
    from pathlib import Path

    from trainer.bench import stage2_windows

    seconds = stage2_windows(replay, str(Path(__file__).resolve().parents[1] / "configs/model/sam2act_plus_cpu.yaml"),
                             window=2, repeats=1)
    assert set(seconds) == {"computed", "kept"} and min(seconds.values()) > 0


def test_the_bench_variants_train_the_same_batches_from_the_same_start(replay):
    """``trainer.bench variants=...``: each variant starts from the same weights and trains on the same batches, so
    eager twice ends at the same loss and a numerically equivalent kernel (math attention) next to it."""
    from pathlib import Path

    from sam2act_ms.models.config import load_model_config
    from trainer.bench import variant_steps

    config = load_model_config(Path(__file__).resolve().parents[1] / "configs/model/sam2act_cpu.yaml")
    runs = {v: variant_steps(replay, config, batch_size=2, steps=1, variant=v) for v in ("eager", "math", "bf16")}
    again = variant_steps(replay, config, batch_size=2, steps=1, variant="eager")
    assert again["loss"] == runs["eager"]["loss"]
    assert runs["math"]["loss"] == pytest.approx(runs["eager"]["loss"], rel=1e-4)
    assert runs["bf16"]["loss"] == pytest.approx(runs["eager"]["loss"], rel=0.05)
    assert all(r["first_s"] > 0 and r["step_s"] > 0 for r in runs.values())

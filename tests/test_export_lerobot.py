"""The LeRobot export (``python -m tasks.export_lerobot``): a v3.0 dataset of the demos, read back here the way
LeRobot reads it, and by ``lerobot`` itself in ``make test-slow`` where it is installed.

``lerobot`` is not in this project's environment: lerobot 0.4.4 (the release that reads v3.0) requires
torch < 2.11 and numpy >= 2, against the project's torch 2.14 and numpy < 2 (mani-skill's mplib). So the default
test checks the files against the format's published schema instead: ``meta/info.json`` (version, fps, paths,
features), ``meta/tasks.parquet`` (pandas, the task as index), ``meta/episodes`` (one row per episode: its data and
video files, its frame range), the data parquet files (one column per feature, fixed-size float32 lists for
vectors), ``meta/stats.json``, and H.264 videos of ``length`` frames at ``fps``.
"""
from __future__ import annotations

import dataclasses
import json

import imageio_ffmpeg
import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pd = pytest.importorskip("pandas")
import pyarrow.parquet as pq  # noqa: E402

import tasks.lerobot_dataset.export as lerobot_export  # noqa: E402
from tasks.export_lerobot import main as export_main  # noqa: E402
from tasks.lerobot_dataset.episodes import Renderers  # noqa: E402
from tasks.lerobot_dataset.layout import chunk_file  # noqa: E402
from sam2act_ms.data.episode_file import iter_episodes  # noqa: E402
from sam2act_ms.utils.video import mp4_info  # noqa: E402

STRIDE = 20  # the fixture's obs_every: every exported state is stored, nothing is rendered


def demos_in_order(root):
    return [e for task in ("PutBlockBack-v1", "ReopenDrawer-v1") for e in iter_episodes(root / task)]


def first_frame(path) -> np.ndarray:
    reader = imageio_ffmpeg.read_frames(str(path))
    width, height = next(reader)["size"]
    frame = np.frombuffer(next(reader), np.uint8).reshape(height, width, 3)
    reader.close()
    return frame


def test_the_export_is_a_lerobot_v3_dataset_of_the_demos(memorybench_demos, tmp_path, capsys):
    out = tmp_path / "lerobot"
    assert export_main([f"demos={memorybench_demos}", f"out={out}"]) == 0
    assert "3 episodes" in capsys.readouterr().out and not (tmp_path / ".lerobot.partial").exists()
    info = json.loads((out / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 1 and info["robot_type"] == "panda"
    assert "source of truth" in info["sam2act_ms"]["source_of_truth"] and info["sam2act_ms"]["stride"] == STRIDE
    features = info["features"]
    cameras = [k for k, f in features.items() if f["dtype"] == "video"]
    assert len(cameras) == 5 and features["observation.state"]["shape"] == [9]
    tasks = pd.read_parquet(out / "meta/tasks.parquet")
    episodes = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    demos = demos_in_order(memorybench_demos)
    assert [(e["env_id"], e["seed"], e["variation"]) for e in episodes] == \
        [(d.trajectory.env_id, d.seed, d.meta["variation"]) for d in demos]
    assert info["total_episodes"] == 3 and info["total_frames"] == episodes[-1]["dataset_to_index"]
    for row, demo in zip(episodes, demos):
        n = row["length"]
        assert n == -(-demo.trajectory.num_steps // STRIDE) and row["dataset_to_index"] - row["dataset_from_index"] == n
        assert row["tasks"] == [demo.meta["instruction"]]
        data = pq.read_table(out / info["data_path"].format(chunk_index=row["data/chunk_index"],
                                                            file_index=row["data/file_index"]))
        assert set(data.column_names) == {k for k, f in features.items() if f["dtype"] != "video"}
        assert data.schema.field("observation.state").type == pa.list_(pa.float32(), 9)
        assert data.schema.field("keyframe").type == pa.bool_()
        columns = data.to_pydict()
        assert columns["index"] == list(range(row["dataset_from_index"], row["dataset_to_index"]))
        np.testing.assert_allclose(columns["timestamp"], np.arange(n) / info["fps"])
        assert set(columns["episode_index"]) == {row["episode_index"]}
        task_index = columns["task_index"][0]
        assert tasks.iloc[task_index].name == demo.meta["instruction"]
        assert int(tasks.loc[demo.meta["instruction"]].task_index) == task_index
        states = np.arange(n) * STRIDE
        traj = demo.trajectory
        np.testing.assert_allclose(columns["observation.state"], traj.qpos[states], atol=1e-6)
        np.testing.assert_allclose(columns["observation.tcp_pose"], traj.tcp_pose[states], atol=1e-6)
        np.testing.assert_allclose(columns["action"], traj.actions[np.minimum(states + STRIDE, traj.num_steps) - 1])
        marked = set(np.minimum(demo.keyframes.index // STRIDE, n - 1))
        assert {i for i, k in enumerate(columns["keyframe"]) if k} == marked
        assert any(columns["memory_decision"]) == bool(traj.memory_decision.any())
        for key in cameras:
            video = out / info["video_path"].format(video_key=key, chunk_index=row[f"videos/{key}/chunk_index"],
                                                    file_index=row[f"videos/{key}/file_index"])
            held = mp4_info(video)
            assert (held["codec"], held["pix_fmt"], held["fps"], held["frames"]) == ("h264", "yuv420p", 1, n)
            assert [held["height"], held["width"], 3] == features[key]["shape"]
            assert row[f"videos/{key}/to_timestamp"] - row[f"videos/{key}/from_timestamp"] == n / info["fps"]
        stored = demo.observation(0)["sensor_data"]["front"]["rgb"]
        assert np.abs(first_frame(out / info["video_path"].format(
            video_key="observation.images.front", **chunk_file(row["episode_index"])))
            .astype(float) - stored).mean() < 8
    stats = json.loads((out / "meta/stats.json").read_text())
    assert np.asarray(stats["observation.images.front"]["mean"]).shape == (3, 1, 1)
    assert stats["action"]["count"] == [info["total_frames"]] and len(stats["action"]["std"]) == 8
    # Done is done: the same demos again leave the dataset alone; other demos into it are refused.
    stamps = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    assert export_main([f"demos={memorybench_demos}", f"out={out}"]) == 0
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == stamps
    with pytest.raises(SystemExit):
        export_main([f"demos={memorybench_demos}", f"out={out}", "tasks=ReopenDrawer-v1"])
    with pytest.raises(SystemExit):
        export_main([f"demos={memorybench_demos}", f"out={tmp_path / 'x'}", "stride=3"])
    assert "20 Hz / 3 is not" in capsys.readouterr().err


def test_an_interrupted_export_resumes_and_unstored_states_are_rendered_alike(memorybench_demos, tmp_path,
                                                                              monkeypatch):
    out = tmp_path / "lerobot"
    argv = [f"demos={memorybench_demos}", f"out={out}", "tasks=ReopenDrawer-v1"]
    real = lerobot_export.export_episode

    def second_fails(root, plan, source, *rest):
        if source.index == 1:
            raise KeyboardInterrupt
        return real(root, plan, source, *rest)

    monkeypatch.setattr(lerobot_export, "export_episode", second_fails)
    with pytest.raises(KeyboardInterrupt):
        export_main(argv)
    partial = tmp_path / ".lerobot.partial"
    assert not out.exists() and (partial / ".episodes/episode_000000.json").exists()
    first = partial / "videos/observation.images.front/chunk-000/file-000.mp4"
    stamp = first.stat().st_mtime_ns
    monkeypatch.setattr(lerobot_export, "export_episode", real)
    assert export_main(argv) == 0  # the committed episode is kept, the other one written
    assert (out / "videos/observation.images.front/chunk-000/file-000.mp4").stat().st_mtime_ns == stamp
    assert not partial.exists() and not (out / ".episodes").exists()
    assert json.loads((out / "meta/info.json").read_text())["total_episodes"] == 2
    # A stride finer than obs_every renders the states the demos did not store, as the demos rendered theirs.
    episode = next(iter_episodes(memorybench_demos / "ReopenDrawer-v1"))
    unstored = dataclasses.replace(episode, frame_index=np.zeros(0, np.int64))
    renderers = Renderers()
    rendered = renderers.images(unstored, np.array([0, STRIDE]))
    renderers.close()
    for i, t in enumerate((0, STRIDE)):
        stored = episode.observation(t)["sensor_data"]
        for camera, images in rendered.items():
            np.testing.assert_array_equal(images[i], stored[camera]["rgb"])


@pytest.mark.slow
def test_lerobot_loads_the_export(memorybench_demos, tmp_path):
    """Where ``lerobot`` (>= 0.4, format v3.0) is installed: its own loader reads the export, frames and videos."""
    lerobot_dataset = pytest.importorskip("lerobot.datasets.lerobot_dataset")
    out = tmp_path / "lerobot"
    export_main([f"demos={memorybench_demos}", f"out={out}"])
    dataset = lerobot_dataset.LeRobotDataset("local/sam2act_ms", root=out)
    assert dataset.num_episodes == 3 and len(dataset) == dataset.meta.total_frames
    item = dataset[len(dataset) - 1]
    assert item["observation.images.front"].shape == (3, 64, 64) and item["action"].shape == (8,)
    assert item["task"] == dataset.meta.tasks.iloc[int(item["task_index"])].name

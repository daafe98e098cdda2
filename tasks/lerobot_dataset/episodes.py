"""One episode of the export: its frames (one every ``stride`` control steps), its videos (one H.264 MP4 per camera),
its data file, and the commit record that marks it done (with the sums its stats are made of)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sam2act_ms.data.episode import Episode
from sam2act_ms.data.episode_file import load_episode
from sam2act_ms.utils.io import atomic_path, write_json_atomic
from tasks.lerobot_dataset.layout import DATA_PATH, VIDEO_GOP, VIDEO_PATH, chunk_file, progress_path, video_key
from tasks.lerobot_dataset.plan import Plan, Source
from tasks.recording.render import ObservationRenderer


def frame_columns(episode: Episode, source: Source, stride: int, fps: int, task_index: int) -> dict[str, np.ndarray]:
    """The data-file columns of one episode: (n,) or (n, D) arrays, n = ceil(T / stride) frames."""
    traj, n = episode.trajectory, source.length
    states = np.arange(n) * stride  # (n,) state shown by each frame
    ends = np.minimum(states + stride, traj.num_steps)  # (n,) its control steps are states[i] .. ends[i] - 1
    keyframe = np.zeros(n, bool)
    keyframe[np.minimum(episode.keyframes.index // stride, n - 1)] = True
    return {
        "observation.state": traj.qpos[states].astype(np.float32),
        "observation.tcp_pose": traj.tcp_pose[states].astype(np.float32),
        "action": traj.actions[ends - 1].astype(np.float32),
        "keyframe": keyframe,
        "memory_decision": np.array([traj.memory_decision[a:b].any() for a, b in zip(states, ends)]),
        "ignore_collision": np.array([traj.ignore_collision[a:b].any() for a, b in zip(states, ends)]),
        "timestamp": (np.arange(n) / fps).astype(np.float32),
        "frame_index": np.arange(n, dtype=np.int64),
        "episode_index": np.full(n, source.index, np.int64),
        "index": source.start + np.arange(n, dtype=np.int64),
        "task_index": np.full(n, task_index, np.int64),
    }


class Renderers:
    """Camera envs that render states the demos did not store, one per set of env kwargs, built on first use."""

    def __init__(self):
        self._built: dict[str, ObservationRenderer] = {}

    def images(self, episode: Episode, states: np.ndarray) -> dict[str, np.ndarray]:
        """{camera: (F, H, W, 3) uint8} of ``states`` of ``episode`` (stored where rendered, else rendered)."""
        stored = np.isin(states, episode.frame_index)
        cameras = episode.meta["cameras"]
        out = {c: np.empty((len(states), *episode.observations["sensor_data"][c]["rgb"].shape[1:]), np.uint8)
               for c in cameras}
        rows = np.searchsorted(episode.frame_index, states[stored])
        for c in cameras:
            out[c][stored] = episode.observations["sensor_data"][c]["rgb"][rows]
        if not stored.all():
            rendered = self._renderer(episode).render(episode.trajectory, states[~stored])
            for c in cameras:
                out[c][~stored] = rendered["sensor_data"][c]["rgb"]
        return out

    def _renderer(self, episode: Episode) -> ObservationRenderer:
        kwargs = episode.meta["render_env_kwargs"]
        key = json.dumps([episode.trajectory.env_id, kwargs], sort_keys=True)
        if key not in self._built:
            self._built[key] = ObservationRenderer(episode.trajectory.env_id, **kwargs)
        return self._built[key]

    def close(self) -> None:
        for renderer in self._built.values():
            renderer.close()


def moments(x: np.ndarray, axis: tuple[int, ...]) -> dict:
    """Sums that add up across episodes: frames, elements per value, sum, sum of squares, min, max over ``axis``."""
    x = x.astype(np.float64)
    return {"frames": int(x.shape[0]), "elements": int(np.prod([x.shape[a] for a in axis])),
            "sum": x.sum(axis).tolist(), "sumsq": np.square(x).sum(axis).tolist(),
            "min": x.min(axis).tolist(), "max": x.max(axis).tolist()}


def export_episode(root: Path, plan: Plan, source: Source, task_index: int, renderers: Renderers) -> dict:
    """Write one episode's videos, then its data file, then its commit record -> the record."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from sam2act_ms.utils.video import Mp4Writer

    episode = load_episode(source.json_path)
    columns = frame_columns(episode, source, plan.stride, plan.fps, task_index)
    images = renderers.images(episode, np.arange(source.length) * plan.stride)
    place = chunk_file(source.index)
    for camera, frames in images.items():
        with Mp4Writer(root / VIDEO_PATH.format(video_key=video_key(camera), **place), plan.fps,
                       gop=VIDEO_GOP) as writer:
            for frame in frames:
                writer.write(frame)
    arrays = {k: pa.FixedSizeListArray.from_arrays(v.reshape(-1), v.shape[1]) if v.ndim == 2 else pa.array(v)
              for k, v in columns.items()}
    with atomic_path(root / DATA_PATH.format(**place)) as tmp:
        pq.write_table(pa.table(arrays), tmp)
    stats = {k: moments(columns[k], (0,)) for k in ("observation.state", "observation.tcp_pose", "action")}
    stats.update({video_key(c): moments(f / 255.0, (0, 1, 2)) for c, f in images.items()})
    record = {"source": source.identity(), "length": source.length, "stride": plan.stride, "stats": stats}
    write_json_atomic(progress_path(root, source.index), record)
    return record

"""Export demonstrations as a LeRobot dataset, format v3.0 (what ``lerobot`` 0.4's ``LeRobotDataset`` reads).

    python -m tasks.export_lerobot --demos data/demos --out data/lerobot/demos [--tasks ReopenDrawer-v1 ...]
        [--stride 10]

One LeRobot frame every ``--stride`` control steps (default: the demos' ``--obs-every``, whose states are already
rendered; a smaller stride renders the states in between from their ``env_states``), so ``fps`` = control
frequency / stride, a whole number. Frame i of an episode shows state t = i * stride:

- ``observation.images.<camera>``: each camera's RGB, one H.264 MP4 per episode and camera;
- ``observation.state``: the 9 joint positions (7 arm joints, 2 fingers); ``observation.tcp_pose``: x y z qw qx qy qz;
- ``action``: the 7 arm joint targets and the gripper command at the frame's last control step (at stride 1, the
  action taken from state t);
- ``keyframe``: the frame holds a keyframe state (t <= k < t + stride; the last frame also holds the final state);
  ``memory_decision`` and ``ignore_collision``: the demonstrator's annotations of the frame's control steps;
- the task is the episode's instruction; ``meta/episodes`` also holds each episode's ``env_id``, ``seed``,
  ``variation``, keyframe count and its source h5 with that file's sha256.

The ManiSkill h5 stays the source of truth (replay needs its ``env_states``; depth and the camera parameters are
there too); ``meta/info.json`` says so in its ``sam2act_ms`` block. The export is written into a hidden
``.<out>.partial`` folder beside ``--out``, episode by episode (an interrupted export resumes there), then renamed
onto ``--out``; an ``--out`` that holds this export of the same demos is left as it is.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import math
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sam2act_ms.data.episode import ARM_JOINTS, Episode
from sam2act_ms.data.episode_file import (EPISODES_DIRNAME, CorruptEpisodeError, episode_paths, iter_episodes,
                                          load_episode)
from sam2act_ms.utils.cli import InputError, MissingInputError, check_output_dir, input_errors, make_parser, \
    positive_int
from sam2act_ms.utils.io import atomic_path, write_json_atomic
from tasks.recording.render import ObservationRenderer

CODEBASE_VERSION = "v3.0"  # LeRobot's dataset format (lerobot >= 0.4.0 reads it)
ROBOT_TYPE = "panda"
CHUNK_SIZE = 1000  # files per chunk folder, LeRobot's default
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
TASKS_PATH = "meta/tasks.parquet"
TCP_NAMES = ["x", "y", "z", "qw", "qx", "qy", "qz"]
FLAGS = ("keyframe", "memory_decision", "ignore_collision")
VIDEO_GOP = 2  # frames between stream keyframes: LeRobot's decoders seek to every frame they read
SOURCE_OF_TRUTH = ("The ManiSkill trajectories (h5 + json per episode, sam2act_ms.data.episode_file) are the source "
                   "of truth: replay needs their env_states (python -m tasks.replay --traj-path <h5> "
                   "--use-env-states), and they hold every control step, depth and the camera parameters. This "
                   "dataset is a view of them at one frame per `stride` control steps.")
PROGRESS_DIR = ".episodes"  # in the partial folder: one commit record per exported episode


def video_key(camera: str) -> str:
    return f"observation.images.{camera}"


def chunk_file(episode_index: int) -> dict[str, int]:
    """One data file and one video file per episode: their chunk and file indices."""
    return {"chunk_index": episode_index // CHUNK_SIZE, "file_index": episode_index % CHUNK_SIZE}


@dataclass
class Source:
    """One demo to export and where its frames go in the dataset."""

    index: int  # episode_index
    task: str  # env id
    seed: int
    json_path: Path
    length: int  # frames: ceil(T / stride), T control steps
    start: int  # global index of its first frame
    instruction: str
    variation: int | None
    num_keyframes: int
    h5_sha256: str

    def identity(self) -> dict:
        """What makes a committed episode of the export this demo's."""
        return {"task": self.task, "seed": self.seed, "h5_sha256": self.h5_sha256}


@dataclass
class Plan:
    sources: list[Source]
    stride: int
    control_freq: float  # Hz
    fps: int  # control_freq / stride
    cameras: list[str]
    joint_names: list[str]  # observation.state's
    action_names: list[str]  # the arm joints' targets, then the gripper command


def plan_export(demos: Path, tasks: list[str] | None, stride: int | None) -> Plan:
    """The committed successful demos under ``demos/<task>/episodes`` (``tasks``: those tasks; default: every task
    folder) in task and seed order, checked to share cameras, image size and control frequency."""
    task_dirs = [demos / t for t in tasks] if tasks else sorted(p.parent for p in demos.glob(f"*/{EPISODES_DIRNAME}"))
    missing = [d.name for d in task_dirs if not (d / EPISODES_DIRNAME).is_dir()]
    if missing:
        raise MissingInputError(f"--tasks: no {missing} demos under --demos={str(demos)!r}")
    episodes = [(d, e) for d in task_dirs for e in iter_episodes(d, load_observations=False)]
    if not episodes:
        raise MissingInputError(f"--demos={str(demos)!r}: no committed successful episodes in {task_dirs}")
    first = episodes[0][1].meta
    shared = ("cameras", "image_size", "control_freq", "joint_names")
    for task_dir, e in episodes:
        differ = [k for k in shared if e.meta.get(k) != first.get(k)]
        if differ:
            raise InputError(f"{task_dir.name} seed {e.seed} differs from the first episode in {differ}: export "
                             f"them apart")
    stride = stride or _common_obs_every([e for _, e in episodes])
    control_freq = float(first["control_freq"])
    fps = control_freq / stride
    if fps != int(fps):
        raise InputError(f"--stride {stride}: LeRobot's fps must be a whole number, and {control_freq:g} Hz / "
                         f"{stride} is not")
    sources, start = [], 0
    for index, (task_dir, e) in enumerate(episodes):
        json_path = episode_paths(task_dir, e.seed)["json"]
        length = math.ceil(e.trajectory.num_steps / stride)
        sources.append(Source(index, e.trajectory.env_id, e.seed, json_path, length, start,
                              e.meta["instruction"], e.meta.get("variation"), len(e.keyframes),
                              json.loads(json_path.read_text())["sam2act_ms"]["h5_sha256"]))
        start += length
    joint_names = list(first["joint_names"])
    action_names = joint_names[:ARM_JOINTS] + ["gripper"]
    action_dim = episodes[0][1].trajectory.actions.shape[1]
    if len(action_names) != action_dim:
        raise InputError(f"actions have {action_dim} values; expected {len(action_names)} ({action_names})")
    return Plan(sources, stride, control_freq, int(fps), list(first["cameras"]), joint_names, action_names)


def _common_obs_every(episodes: list[Episode]) -> int:
    values = sorted({int(e.meta["obs_every"]) for e in episodes})
    if len(values) > 1:
        raise InputError(f"the demos were rendered every {values} states: give --stride")
    return values[0]


def features(plan: Plan, video: dict) -> dict[str, dict]:
    """LeRobot's ``features`` of ``info.json``: every column of the data files, and the videos (``video``: what the
    first video file holds, ``sam2act_ms.utils.video.mp4_info``; all are written alike)."""
    height, width = video["height"], video["width"]
    video_info = {"video.height": height, "video.width": width, "video.codec": video["codec"],
                  "video.pix_fmt": video["pix_fmt"], "video.is_depth_map": False, "video.fps": plan.fps,
                  "video.channels": 3, "has_audio": False}
    out: dict[str, dict] = {video_key(c): {"dtype": "video", "shape": [height, width, 3],
                                           "names": ["height", "width", "channels"], "info": video_info}
                            for c in plan.cameras}
    out["observation.state"] = {"dtype": "float32", "shape": [len(plan.joint_names)], "names": plan.joint_names}
    out["observation.tcp_pose"] = {"dtype": "float32", "shape": [7], "names": TCP_NAMES}
    out["action"] = {"dtype": "float32", "shape": [len(plan.action_names)], "names": plan.action_names}
    out.update({flag: {"dtype": "bool", "shape": [1], "names": None} for flag in FLAGS})
    out.update({name: {"dtype": dtype, "shape": [1], "names": None} for name, dtype in (
        ("timestamp", "float32"), ("frame_index", "int64"), ("episode_index", "int64"), ("index", "int64"),
        ("task_index", "int64"))})
    return out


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


def stats_from_moments(parts: list[dict], image: bool) -> dict[str, list]:
    """LeRobot's per-feature stats (min, max, mean, std, count); images per channel, shaped (3, 1, 1), in [0, 1]."""
    elements = sum(p["elements"] for p in parts)
    mean = np.sum([p["sum"] for p in parts], axis=0) / elements
    std = np.sqrt(np.maximum(np.sum([p["sumsq"] for p in parts], axis=0) / elements - mean ** 2, 0.0))
    stats = {"min": np.min([p["min"] for p in parts], axis=0), "max": np.max([p["max"] for p in parts], axis=0),
             "mean": mean, "std": std}
    shape = (3, 1, 1) if image else (-1,)
    out = {k: v.reshape(shape).tolist() for k, v in stats.items()}
    out["count"] = [sum(p["frames"] for p in parts)]
    return out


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


def progress_path(root: Path, index: int) -> Path:
    return root / PROGRESS_DIR / f"episode_{index:06d}.json"


def resume(root: Path, plan: Plan) -> dict[int, dict]:
    """The commit records of an interrupted export of the same plan in ``root`` ({episode_index: record}); a
    partial folder of another plan (other demos, another stride) is deleted: the export starts over."""
    if not root.exists():
        return {}
    expected = {s.index: {"source": s.identity(), "length": s.length, "stride": plan.stride} for s in plan.sources}
    records = {}
    for path in sorted((root / PROGRESS_DIR).glob("episode_*.json")):
        record = json.loads(path.read_text())
        index = int(path.stem.split("_")[1])
        if {k: record.get(k) for k in ("source", "length", "stride")} != expected.get(index):
            shutil.rmtree(root)
            return {}
        records[index] = record
    return records


def write_metadata(root: Path, plan: Plan, tasks: list[str], records: list[dict], demos: Path) -> dict:
    """meta/tasks.parquet, meta/episodes, meta/stats.json and, last, meta/info.json -> info."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    from sam2act_ms.utils.video import mp4_info

    with atomic_path(root / TASKS_PATH) as tmp:
        pd.DataFrame({"task_index": np.arange(len(tasks), dtype=np.int64)}, index=tasks).to_parquet(tmp)
    rows: dict[str, list] = {}
    for s in plan.sources:
        place = chunk_file(s.index)
        row = {"episode_index": s.index, "tasks": [s.instruction], "length": s.length,
               "data/chunk_index": place["chunk_index"], "data/file_index": place["file_index"],
               "dataset_from_index": s.start, "dataset_to_index": s.start + s.length}
        for c in plan.cameras:
            row.update({f"videos/{video_key(c)}/chunk_index": place["chunk_index"],
                        f"videos/{video_key(c)}/file_index": place["file_index"],
                        f"videos/{video_key(c)}/from_timestamp": 0.0,
                        f"videos/{video_key(c)}/to_timestamp": s.length / plan.fps})
        row.update({"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0, "env_id": s.task,
                    "seed": s.seed, "variation": s.variation, "num_keyframes": s.num_keyframes,
                    "source_h5": str(s.json_path.with_suffix(".h5").relative_to(demos)),
                    "source_h5_sha256": s.h5_sha256})
        for k, v in row.items():
            rows.setdefault(k, []).append(v)
    with atomic_path(root / EPISODES_PATH) as tmp:
        pq.write_table(pa.table(rows), tmp)
    keys = list(records[0]["stats"])
    stats = {k: stats_from_moments([r["stats"][k] for r in records], k.startswith("observation.images."))
             for k in keys}
    write_json_atomic(root / "meta/stats.json", stats)
    total = sum(s.length for s in plan.sources)
    info = {
        "codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE, "total_episodes": len(plan.sources),
        "total_frames": total, "total_tasks": len(tasks), "chunks_size": CHUNK_SIZE, "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200, "fps": plan.fps, "splits": {"train": f"0:{len(plan.sources)}"},
        "data_path": DATA_PATH, "video_path": VIDEO_PATH,
        "features": features(plan, mp4_info(root / VIDEO_PATH.format(video_key=video_key(plan.cameras[0]),
                                                                      **chunk_file(0)))),
        "sam2act_ms": {"source_of_truth": SOURCE_OF_TRUTH, "exporter": "python -m tasks.export_lerobot",
                       "demos": str(demos.resolve()), "stride": plan.stride, "control_freq": plan.control_freq,
                       "sources": [s.identity() for s in plan.sources]},
    }
    write_json_atomic(root / "meta/info.json", info)
    return info


def export(demos: str | Path, out: str | Path, tasks: list[str] | None = None, stride: int | None = None) -> dict:
    """Export (or finish exporting) the demos under ``demos`` into ``out`` -> its ``info.json``."""
    demos, out = Path(demos), Path(out)
    plan = plan_export(demos, tasks, stride)
    identities = [s.identity() for s in plan.sources]
    if (out / "meta/info.json").exists():
        info = json.loads((out / "meta/info.json").read_text())
        block = info.get("sam2act_ms", {})
        if block.get("sources") == identities and block.get("stride") == plan.stride:
            return info
        raise InputError(f"--out={str(out)!r} holds a LeRobot export of other demos; remove it or name another")
    if out.exists() and any(out.iterdir()):
        raise InputError(f"--out={str(out)!r} is a folder that is not empty; name a new one")
    root = out.parent / f".{out.name}.partial"
    instructions = list(dict.fromkeys(s.instruction for s in plan.sources))
    done = resume(root, plan)
    renderers = Renderers()
    records = []
    try:
        for source in tqdm(plan.sources, desc="export", unit="episode"):
            record = done.get(source.index)
            if record is None:
                record = export_episode(root, plan, source, instructions.index(source.instruction), renderers)
            records.append(record)
    finally:
        renderers.close()
    info = write_metadata(root, plan, instructions, records, demos)
    shutil.rmtree(root / PROGRESS_DIR)
    for stray in root.rglob(".*.tmp"):  # temp files of a run that was killed mid-write
        stray.unlink()
    if out.exists():
        out.rmdir()  # empty, checked above
    root.rename(out)
    return info


def build_parser() -> argparse.ArgumentParser:
    parser = make_parser("tasks.export_lerobot", __doc__)
    parser.add_argument("--demos", required=True, help="demos root of tasks.generate (<demos>/<task>/episodes)")
    parser.add_argument("--out", required=True, help="the LeRobot dataset folder to write")
    parser.add_argument("--tasks", nargs="+", default=None, metavar="TASK",
                        help="task folders under --demos to export (default: all of them)")
    parser.add_argument("--stride", type=positive_int, default=None,
                        help="control steps per LeRobot frame; it must divide the control frequency (default: the "
                             "demos' --obs-every: no rendering)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with input_errors(parser, CorruptEpisodeError):
        missing = [m for m in ("pyarrow", "pandas") if importlib.util.find_spec(m) is None]
        if missing:
            raise InputError(f"the export needs {' and '.join(missing)}: pip install -e '.[lerobot]'")
        if not Path(args.demos).is_dir():
            raise MissingInputError(f"--demos={args.demos!r}: no such folder")
        check_output_dir(args.out, "--out")
        info = export(args.demos, args.out, args.tasks, args.stride)
    print(f"{info['total_episodes']} episodes, {info['total_frames']} frames at {info['fps']} fps "
          f"(LeRobot {info['codebase_version']}) -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

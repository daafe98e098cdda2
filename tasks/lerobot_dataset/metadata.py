"""The export's ``meta/`` folder: ``tasks.parquet``, ``episodes/``, ``stats.json`` and, last, ``info.json`` (its
``features`` and the ``sam2act_ms`` block that names the source demos)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sam2act_ms.utils.io import atomic_path, write_json_atomic
from tasks.lerobot_dataset.layout import (CHUNK_SIZE, CODEBASE_VERSION, DATA_PATH, EPISODES_PATH, FLAGS, ROBOT_TYPE,
                                          SOURCE_OF_TRUTH, TASKS_PATH, TCP_NAMES, VIDEO_PATH, chunk_file, video_key)
from tasks.lerobot_dataset.plan import Plan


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

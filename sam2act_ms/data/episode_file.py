"""Demonstration episodes (``sam2act_ms.data.episode``) on disk: the format, the writer and the reader.

One episode per seed, in ``<task_dir>/episodes/``:

``seed_<seed>.h5`` (one ManiSkill trajectory group ``traj_<seed>``, so ManiSkill's replay tools read it)::

    actions            (T, A) float32      pd_joint_pos targets + gripper command
    terminated, truncated, success [, fail]   (T,) bool, after each action
    env_states/...     (T+1, ...)          env.get_state_dict() of every state, batch dim dropped
    dense/qpos, dense/qvel (T+1, Q), dense/tcp_pose (T+1, 7) xyz+wxyz, dense/gripper_open (T+1,) bool
    dense/ignore_collision (T,) bool       annotation of the motion segment each action belongs to
    dense/memory_decision (T,) bool        the motion's goal depends on the variation and comes after the cue
    dense/info/<key>   (T+1,)              info flags (evaluate()) after reset and after each action
    keyframes/index    (K,) int64          state indices, see sam2act_ms.data.keyframes
    keyframes/{tcp_pose (K,7), gripper_open (K,), qpos (K,Q), ignore_collision (K,), memory_decision (K,)}
    keyframes/{target_pose (K,7), target_gripper_open (K,), target_ignore_collision (K,)}
                                           the label seen from keyframe k: keyframe k+1 (the last repeats itself)
    rendered_obs/frame_index (F,) int64    states rendered: every N-th state and every keyframe
    rendered_obs/...   (F, ...)            the rgb+depth observation tree of ManiSkill (agent, extra,
                                           sensor_param/<cam>/{intrinsic_cv, extrinsic_cv, cam2world_gl},
                                           sensor_data/<cam>/{rgb uint8 (F,H,W,3), depth int16 mm (F,H,W,1)})

``seed_<seed>.json`` (ManiSkill's trajectory json: ``env_info``, ``episodes[1]``; plus a ``sam2act_ms`` block
holding the h5 size and sha256). The json is written last and atomically: it is the commit record. An h5
without json, or whose size/hash differs from the json, is an incomplete episode and is never read.

``seed_<seed>.failed.json``: the demonstrator failed on this seed; no trajectory is kept.
"""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Iterable, Iterator

import h5py
import numpy as np

from sam2act_ms.data.episode import Episode, Keyframes, NestedArrays, Trajectory
from sam2act_ms.utils.io import atomic_path, sha256_file, write_json_atomic

FORMAT_VERSION = 2
EPISODES_DIRNAME = "episodes"
_EPISODE_JSON = re.compile(r"seed_\d+\.json")


class CorruptEpisodeError(RuntimeError):
    """An episode on disk is incomplete or does not match its commit record."""


def _write_nested(group: h5py.Group, tree: NestedArrays) -> None:
    """Groups and datasets in sorted key order: the dicts' own order can follow PYTHONHASHSEED (ManiSkill builds a
    camera's rgb / depth from a set), and the file's bytes (its sha256 is the commit record) must not."""
    for key, value in sorted(tree.items()):
        if isinstance(value, dict):
            _write_nested(group.create_group(key, track_order=True), value)
        elif key in ("rgb", "depth", "segmentation"):
            group.create_dataset(
                key, data=value, compression="gzip", compression_opts=4, chunks=(1, *value.shape[1:])
            )
        else:
            group.create_dataset(key, data=value)


def _read_nested(group: h5py.Group) -> NestedArrays:
    return {k: _read_nested(v) if isinstance(v, h5py.Group) else v[()] for k, v in group.items()}


def _dataset_lengths(group: h5py.Group, prefix: str = "") -> Iterator[tuple[str, int]]:
    for k, v in group.items():
        if isinstance(v, h5py.Group):
            yield from _dataset_lengths(v, f"{prefix}{k}/")
        else:
            yield f"{prefix}{k}", v.shape[0] if v.shape else 0


def _to_json(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if hasattr(value, "tolist"):  # torch tensors
        return value.tolist()
    return value


# --------------------------------------------------------------------------------------------------
# paths


def episode_stem(seed: int) -> str:
    return f"seed_{seed:07d}"


def episode_paths(task_dir: str | Path, seed: int) -> dict[str, Path]:
    base = Path(task_dir) / EPISODES_DIRNAME / episode_stem(seed)
    return {
        "h5": base.with_suffix(".h5"),
        "json": base.with_suffix(".json"),
        "failed": base.with_suffix(".failed.json"),
        "mcap": base.with_suffix(".mcap"),
    }


# --------------------------------------------------------------------------------------------------
# writing


def write_episode(task_dir: str | Path, episode: Episode, env_info: dict) -> Path:
    """Write ``episode`` (h5 first, then its json commit record, both atomically). Returns the json path.

    ``env_info``: ``{"env_id", "env_kwargs", "max_episode_steps"}`` of the env the actions were recorded in.
    """
    traj, kf = episode.trajectory, episode.keyframes
    paths = episode_paths(task_dir, traj.seed)
    with atomic_path(paths["h5"]) as tmp:
        with h5py.File(tmp, "w", track_order=True) as f:
            g = f.create_group(f"traj_{traj.seed}", track_order=True)
            g.create_dataset("actions", data=traj.actions.astype(np.float32))
            g.create_dataset("terminated", data=traj.terminated.astype(bool))
            g.create_dataset("truncated", data=traj.truncated.astype(bool))
            for flag in ("success", "fail"):
                if flag in traj.info:
                    g.create_dataset(flag, data=traj.info[flag][1:].astype(bool))
            _write_nested(g.create_group("env_states", track_order=True), traj.env_states)
            dense = g.create_group("dense", track_order=True)
            for name in ("qpos", "qvel", "tcp_pose", "gripper_open", "ignore_collision", "memory_decision"):
                dense.create_dataset(name, data=getattr(traj, name))
            _write_nested(dense.create_group("info", track_order=True), traj.info)
            kg = g.create_group("keyframes", track_order=True)
            for name in Keyframes.__dataclass_fields__:
                kg.create_dataset(name, data=getattr(kf, name))
            og = g.create_group("rendered_obs", track_order=True)
            og.create_dataset("frame_index", data=episode.frame_index.astype(np.int64))
            _write_nested(og, episode.observations)
    record = {
        "env_info": _to_json(env_info),
        "source_type": "motionplanning",
        "source_desc": "sam2act-ms scripted demonstrator (tasks.generate)",
        "episodes": [
            {
                "episode_id": traj.seed,
                "episode_seed": traj.seed,
                "reset_kwargs": _to_json(traj.reset_kwargs),
                "control_mode": traj.control_mode,
                "elapsed_steps": traj.num_steps,
                "success": bool(episode.success),
                "info": {k: _to_json(v[-1]) for k, v in traj.info.items()},
            }
        ],
        "sam2act_ms": {
            "format_version": FORMAT_VERSION,
            "h5_file": paths["h5"].name,
            "h5_bytes": paths["h5"].stat().st_size,
            "h5_sha256": sha256_file(paths["h5"]),
            "num_keyframes": len(kf),
            "num_rendered_frames": len(episode.frame_index),
            "control_freq": traj.control_freq,
            **_to_json(episode.meta),
        },
    }
    write_json_atomic(paths["json"], record)
    paths["failed"].unlink(missing_ok=True)
    return paths["json"]


def write_failure(task_dir: str | Path, seed: int, reason: str, meta: dict | None = None) -> Path:
    paths = episode_paths(task_dir, seed)
    write_json_atomic(paths["failed"], {"seed": seed, "success": False, "reason": reason, **_to_json(meta or {})})
    return paths["failed"]


# --------------------------------------------------------------------------------------------------
# reading and validation


def read_record(json_path: str | Path) -> dict:
    """The json commit record of an episode, checked against its h5 file (size, sha256, structure)."""
    json_path = Path(json_path)
    try:
        record = json.loads(json_path.read_text())
        block = record["sam2act_ms"]
        episode = record["episodes"][0]
        seed = int(episode["episode_seed"])
        h5_path = json_path.with_name(block["h5_file"])
        expected = (block["h5_bytes"], block["h5_sha256"], episode["elapsed_steps"], block["num_keyframes"])
    except (OSError, ValueError, KeyError, IndexError, TypeError) as e:
        raise CorruptEpisodeError(f"{json_path}: unreadable commit record ({e!r})") from e
    if block.get("format_version") != FORMAT_VERSION:
        raise CorruptEpisodeError(
            f"{json_path}: format_version {block.get('format_version')!r}, this reader needs {FORMAT_VERSION}"
        )
    if not h5_path.is_file():
        raise CorruptEpisodeError(f"{json_path}: its trajectory {h5_path.name} is missing")
    if h5_path.stat().st_size != expected[0] or sha256_file(h5_path) != expected[1]:
        raise CorruptEpisodeError(f"{h5_path}: size or sha256 differs from its commit record (partial write?)")
    try:
        with h5py.File(h5_path, "r") as f:
            g = f[f"traj_{seed}"]
            num_steps = g["actions"].shape[0]
            bad = [(n, k) for n, k in _dataset_lengths(g["env_states"]) if k != num_steps + 1]
            kf = g["keyframes/index"][()]
            frames = g["rendered_obs/frame_index"][()]
    except (OSError, KeyError) as e:
        raise CorruptEpisodeError(f"{h5_path}: unreadable trajectory ({e!r})") from e
    if bad:
        raise CorruptEpisodeError(f"{h5_path}: env_states {bad} should have {num_steps + 1} rows")
    if (num_steps, len(kf)) != expected[2:]:
        raise CorruptEpisodeError(f"{h5_path}: step or keyframe count differs from its commit record")
    if len(kf) == 0 or kf.min() < 1 or kf.max() > num_steps or not np.all(np.isin(kf, frames)):
        raise CorruptEpisodeError(f"{h5_path}: keyframes {kf.tolist()} invalid for {num_steps} steps")
    return record


def episode_status(task_dir: str | Path, seed: int) -> tuple[str, str]:
    """``("complete" | "failed" | "missing" | "corrupt", detail)`` of the episode of ``seed``."""
    paths = episode_paths(task_dir, seed)
    if paths["json"].exists():
        try:
            read_record(paths["json"])
        except CorruptEpisodeError as e:
            return "corrupt", str(e)
        return "complete", ""
    if paths["failed"].exists():
        try:
            return "failed", json.loads(paths["failed"].read_text())["reason"]
        except (OSError, ValueError, KeyError) as e:
            return "corrupt", f"{paths['failed']}: unreadable failure record ({e!r})"
    if paths["h5"].exists():
        return "corrupt", f"{paths['h5']} has no commit record (the run writing it was killed)"
    return "missing", ""


def load_episode(json_path: str | Path, load_observations: bool = True) -> Episode:
    """Load one committed episode; raises CorruptEpisodeError when it is partial or altered."""
    json_path = Path(json_path)
    record = read_record(json_path)
    block, ep = record["sam2act_ms"], record["episodes"][0]
    seed = int(ep["episode_seed"])
    with h5py.File(json_path.with_name(block["h5_file"]), "r") as f:
        g = f[f"traj_{seed}"]
        dense = g["dense"]
        traj = Trajectory(
            env_id=record["env_info"]["env_id"],
            reset_kwargs=ep["reset_kwargs"],
            control_mode=ep["control_mode"],
            control_freq=float(block["control_freq"]),
            actions=g["actions"][()],
            env_states=_read_nested(g["env_states"]),
            qpos=dense["qpos"][()],
            qvel=dense["qvel"][()],
            tcp_pose=dense["tcp_pose"][()],
            gripper_open=dense["gripper_open"][()],
            ignore_collision=dense["ignore_collision"][()],
            memory_decision=dense["memory_decision"][()],
            terminated=g["terminated"][()],
            truncated=g["truncated"][()],
            info=_read_nested(dense["info"]),
        )
        keyframes = Keyframes(**{name: g["keyframes"][name][()] for name in Keyframes.__dataclass_fields__})
        frame_index = g["rendered_obs/frame_index"][()]
        observations = {}
        if load_observations:
            observations = {k: v for k, v in _read_nested(g["rendered_obs"]).items() if k != "frame_index"}
    meta = {k: v for k, v in block.items() if k not in ("h5_file", "h5_bytes", "h5_sha256", "format_version")}
    meta["env_info"] = record["env_info"]
    return Episode(traj, keyframes, frame_index, observations, bool(ep["success"]), meta)


def iter_episodes(
    task_dir: str | Path, seeds: Iterable[int] | None = None, load_observations: bool = True
) -> Iterator[Episode]:
    """Committed successful episodes of ``task_dir`` in seed order (all of them, or those of ``seeds``).

    Corrupt episodes raise CorruptEpisodeError (regenerate them with ``tasks.generate``); seeds whose
    demo failed or that were never generated are skipped.
    """
    episodes_dir = Path(task_dir) / EPISODES_DIRNAME
    if seeds is None:
        json_paths = sorted(p for p in episodes_dir.glob("seed_*.json") if _EPISODE_JSON.fullmatch(p.name))
    else:
        json_paths = [episode_paths(task_dir, s)["json"] for s in seeds]
        json_paths = [p for p in json_paths if p.exists()]
    for path in json_paths:
        episode = load_episode(path, load_observations)
        if episode.success:
            yield episode

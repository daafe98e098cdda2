"""Keyframe replay: demo episodes -> one memory-mapped TensorDict of keyframe transitions -> TorchRL buffers.

A *transition* is (observation at state f, label = the next keyframe after f). Per episode with keyframes
k_0 < ... < k_{K-1}:

- the **chain**: observations at state 0, k_0, ..., k_{K-2}, labelled k_0, ..., k_{K-1} (K transitions, in order);
- the **dense starts**: every ``starts_every``-th rendered state that is not in the chain and lies before the last
  keyframe, labelled with the keyframe that follows it (PerAct / RVT's extra start frames).

Stage 1 samples single transitions from all of them; stage 2 samples windows of consecutive chain transitions
(``sam2act_ms.data.replay_buffers.KeyframeReplay`` opens a built replay and makes those TorchRL buffers).
The storage lays out every chain first, episode after episode, then every dense start, so the chains are one
contiguous, zero-copy slice of the memory map.

On disk (``build_replay``)::

    <out>/transitions/...    TensorDict.memmap: obs/{agent/qpos, sensor_data/<cam>/{rgb, depth},
                             sensor_param/<cam>/{intrinsic_cv, extrinsic_cv}}, target_pos (3), target_quat (4, wxyz),
                             gripper_open, ignore_collision (of the target), keyframe (keyframes reached before the
                             observation, the proprio time step), episode, task, seed, frame, variation, instruction
    <out>/replay.json        the commit record: sources (episode sha256s), sizes, instructions; written last

The directory is built under a temporary name and renamed into place, so a killed build is never read.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from tensordict import TensorDict
from tqdm import tqdm

from sam2act_ms.data.episode import Episode, map_nested
from sam2act_ms.data.episode_file import EPISODES_DIRNAME, CorruptEpisodeError, episode_paths, load_episode
from sam2act_ms.utils.io import write_json_atomic

log = logging.getLogger(__name__)

REPLAY_FORMAT = 1
RECORD_NAME = "replay.json"
STORAGE_NAME = "transitions"
OBS_CAMERA_KEYS = {"sensor_data": ("rgb", "depth"), "sensor_param": ("intrinsic_cv", "extrinsic_cv")}


@dataclass(frozen=True)
class EpisodePlan:
    """Which states of one episode become transitions."""

    json_path: Path
    task: int
    chain_frames: np.ndarray  # (K,) state 0 and every keyframe but the last
    start_frames: np.ndarray  # (D,) dense starts outside the chain


def plan_episode(episode: Episode, starts_every: int) -> tuple[np.ndarray, np.ndarray]:
    """-> (chain frames (K,), dense start frames (D,)) of ``episode``; see the module docstring."""
    keyframes = episode.keyframes.index
    chain = np.concatenate([[0], keyframes[:-1]]).astype(np.int64)
    obs_every = int(episode.meta.get("obs_every", 1))
    if starts_every % obs_every:
        raise ValueError(f"starts_every={starts_every} must be a multiple of the episode's obs_every={obs_every} "
                         f"(seed {episode.seed}): only those states were rendered")
    rendered = episode.frame_index
    starts = rendered[(rendered % starts_every == 0) & (rendered < keyframes[-1]) & ~np.isin(rendered, chain)]
    return chain, starts.astype(np.int64)


def _camera_obs(obs: dict, cameras: Sequence[str]) -> dict:
    missing = [c for c in cameras if c not in obs["sensor_data"]]
    if missing:
        raise KeyError(f"cameras {missing} were not recorded; the demos have {sorted(obs['sensor_data'])}")
    tree: dict = {"agent": {"qpos": obs["agent"]["qpos"]}}
    for group, keys in OBS_CAMERA_KEYS.items():
        tree[group] = {cam: {k: obs[group][cam][k] for k in keys} for cam in cameras}
    return tree


def episode_transitions(episode: Episode, frames: np.ndarray, episode_id: int, task: int,
                        instruction: int, cameras: Sequence[str]) -> TensorDict:
    """The transitions of ``episode`` whose observations are the states ``frames`` -> TensorDict (len(frames),)."""
    kf = episode.keyframes
    pos = np.searchsorted(kf.index, frames, side="right")  # the label: first keyframe after the state
    if (pos >= len(kf)).any():
        raise ValueError(f"seed {episode.seed}: states {frames[pos >= len(kf)].tolist()} have no next keyframe")
    rows = np.searchsorted(episode.frame_index, frames)
    obs = _camera_obs(episode.observations, cameras)

    def take(x: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.ascontiguousarray(x[rows]))

    n = len(frames)
    full = lambda value: torch.full((n,), value, dtype=torch.int64)  # noqa: E731
    return TensorDict({
        "obs": map_nested(obs, take),
        "target_pos": torch.from_numpy(kf.tcp_pose[pos, :3]).float(),
        "target_quat": torch.from_numpy(kf.tcp_pose[pos, 3:]).float(),
        "gripper_open": torch.from_numpy(kf.gripper_open[pos].astype(bool)),
        "ignore_collision": torch.from_numpy(kf.ignore_collision[pos].astype(bool)),
        "keyframe": torch.from_numpy(pos.astype(np.int64)),
        "frame": torch.from_numpy(frames.astype(np.int64)),
        "episode": full(episode_id), "task": full(task), "seed": full(episode.seed),
        "variation": full(int(episode.meta.get("variation", -1))), "instruction": full(instruction),
    }, batch_size=[n])


def _sources(task_dirs: Sequence[Path], max_episodes: int | None) -> list[dict]:
    """Per task: env id and the committed successful episodes (json path, h5 sha256), in seed order.

    Reads the commit records only (no hashing): an up-to-date replay is reused without touching the h5 files, and a
    build validates every episode when it loads it."""
    sources = []
    for task_dir in task_dirs:
        if not (task_dir / EPISODES_DIRNAME).is_dir():
            raise FileNotFoundError(f"{task_dir} holds no {EPISODES_DIRNAME}/ folder; generate demos with "
                                    f"`python -m tasks.generate tasks=<id> out={task_dir.parent}`")
        paths = sorted((task_dir / EPISODES_DIRNAME).glob("seed_*.json"))
        episodes, env_id = [], None
        for path in paths:
            if path.name.endswith(".failed.json"):
                continue
            try:
                record = json.loads(path.read_text())
            except (OSError, ValueError) as e:
                raise CorruptEpisodeError(f"{path}: unreadable commit record ({e!r})") from e
            if not record["episodes"][0]["success"]:
                continue
            env_id = record["env_info"]["env_id"]
            episodes.append({"json": str(path.resolve()), "h5_sha256": record["sam2act_ms"]["h5_sha256"]})
            if max_episodes is not None and len(episodes) == max_episodes:
                break
        if not episodes:
            raise ValueError(f"{task_dir} has no successful committed episodes")
        sources.append({"task_dir": str(task_dir.resolve()), "env_id": env_id, "episodes": episodes})
    return sources


def _sources_digest(sources: list[dict], cameras: Sequence[str], starts_every: int) -> str:
    key = json.dumps({"format": REPLAY_FORMAT, "cameras": list(cameras), "starts_every": starts_every,
                      "episodes": [[e["h5_sha256"] for e in s["episodes"]] for s in sources]}, sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()


def remove_abandoned_partials(out_dir: Path) -> None:
    """Delete the ``.<name>.partial-<pid>`` folders of builds of ``out_dir`` whose process is gone (killed before
    its rename; a build that runs now on this machine keeps its folder)."""
    for partial in out_dir.parent.glob(f".{out_dir.name}.partial-*"):
        pid = partial.name.rsplit("-", 1)[-1]
        if pid.isdigit() and not _process_alive(int(pid)):
            log.info("removing %s, left by a replay build that did not finish", partial)
            shutil.rmtree(partial, ignore_errors=True)


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def build_replay(task_dirs: Sequence[str | Path], out_dir: str | Path, cameras: Sequence[str],
                 starts_every: int = 10, max_episodes: int | None = None, progress: bool = True) -> Path:
    """Write the keyframe replay of the demos in ``task_dirs`` (``data/demos/<task>``) to ``out_dir``.

    Reuses ``out_dir`` when its record matches the same episodes (by h5 sha256), cameras and ``starts_every``;
    otherwise rebuilds it. ``max_episodes``: at most this many successful episodes per task, in seed order.
    """
    task_dirs, out_dir = [Path(d) for d in task_dirs], Path(out_dir)
    if not task_dirs:
        raise ValueError("build_replay needs at least one task directory")
    if starts_every < 1:
        raise ValueError(f"starts_every must be >= 1, got {starts_every}")
    sources = _sources(task_dirs, max_episodes)
    digest = _sources_digest(sources, cameras, starts_every)
    record_path = out_dir / RECORD_NAME
    if record_path.exists():
        try:
            if json.loads(record_path.read_text()).get("digest") == digest:
                log.info("replay %s is up to date", out_dir)
                return out_dir
        except ValueError:
            pass
        log.info("replay %s is stale or unreadable: rebuilding", out_dir)

    plans: list[EpisodePlan] = []
    instructions: list[str] = []
    for task, source in enumerate(sources):
        for entry in source["episodes"]:
            episode = load_episode(entry["json"], load_observations=False)
            chain, starts = plan_episode(episode, starts_every)
            plans.append(EpisodePlan(Path(entry["json"]), task, chain, starts))
    n_chain = sum(len(p.chain_frames) for p in plans)
    n_total = n_chain + sum(len(p.start_frames) for p in plans)

    remove_abandoned_partials(out_dir)
    tmp_dir = out_dir.with_name(f".{out_dir.name}.partial-{os.getpid()}")
    shutil.rmtree(tmp_dir, ignore_errors=True)
    tmp_dir.mkdir(parents=True)
    try:
        storage: TensorDict | None = None
        chain_at, start_at = 0, n_chain
        episodes_meta = []
        for episode_id, plan in enumerate(tqdm(plans, desc="replay", unit="episode", disable=not progress)):
            episode = load_episode(plan.json_path)
            text = str(episode.meta.get("instruction", ""))
            if text not in instructions:
                instructions.append(text)
            parts = [episode_transitions(episode, frames, episode_id, plan.task, instructions.index(text), cameras)
                     for frames in (plan.chain_frames, plan.start_frames)]
            if storage is None:
                template = parts[0][:1].expand(n_total)  # shapes only: memmap_like allocates on disk
                storage = template.memmap_like(tmp_dir / STORAGE_NAME, num_threads=0)
            storage[chain_at:chain_at + len(parts[0])] = parts[0]
            if len(parts[1]):
                storage[start_at:start_at + len(parts[1])] = parts[1]
            episodes_meta.append({"episode": episode_id, "task": plan.task, "seed": episode.seed,
                                  "variation": int(episode.meta.get("variation", -1)),
                                  "chain": [chain_at, chain_at + len(parts[0])], "starts": len(parts[1])})
            chain_at += len(parts[0])
            start_at += len(parts[1])
        write_json_atomic(tmp_dir / RECORD_NAME, {
            "format": REPLAY_FORMAT, "digest": digest, "cameras": list(cameras), "starts_every": starts_every,
            "num_transitions": n_total, "num_chain": n_chain, "instructions": instructions,
            "tasks": [{"env_id": s["env_id"], "task_dir": s["task_dir"], "episodes": len(s["episodes"])}
                      for s in sources],
            "episodes": episodes_meta,
        })
        if out_dir.exists():
            shutil.rmtree(out_dir)
        os.replace(tmp_dir, out_dir)
    finally:
        shutil.rmtree(tmp_dir, ignore_errors=True)
    log.info("replay %s: %d transitions (%d in chains) from %d episodes", out_dir, n_total, n_chain, len(plans))
    return out_dir


def demonstrator_versions(record: dict) -> dict[str, list[str]]:
    """The ``demonstrator_version`` (``tasks.generate``) of the demos a replay was built from, read from their
    commit records: ``{env_id: sorted versions}`` (one each unless the demos mix code; ``"unrecorded"`` for a demo
    of code that predates the field). ``record``: the replay's ``replay.json``. Raises ``FileNotFoundError`` when
    a source episode is gone."""
    versions: dict[str, set[str]] = {task["env_id"]: set() for task in record["tasks"]}
    for episode in record["episodes"]:
        task = record["tasks"][episode["task"]]
        block = json.loads(episode_paths(task["task_dir"], episode["seed"])["json"].read_text())["sam2act_ms"]
        versions[task["env_id"]].add(block.get("demonstrator_version") or "unrecorded")
    return {env_id: sorted(found) for env_id, found in versions.items()}


__all__ = ["OBS_CAMERA_KEYS", "RECORD_NAME", "REPLAY_FORMAT", "STORAGE_NAME", "EpisodePlan", "build_replay",
           "demonstrator_versions", "episode_transitions", "plan_episode"]

"""The held-out demos that open-loop metrics are computed on: the committed episodes of ``tasks.generate``, each
trimmed to the observations of its keyframe chain (state 0, k_0, ..., k_{K-2}; ``sam2act_ms.data.replay``), with
their memory-decision fields checked when they are loaded."""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import torch
from tqdm import tqdm

from sam2act_ms.data.episode import Episode, map_nested
from sam2act_ms.data.episode_file import EPISODES_DIRNAME, iter_episodes
from sam2act_ms.data.replay import OBS_CAMERA_KEYS, plan_episode
from sam2act_ms.data.seeds import TEST_SEED_START, VALIDATION_SEED_START
from sam2act_ms.utils.cli import MissingInputError


def chain_frames(episode: Episode) -> np.ndarray:
    """(K,) the states whose observations are fed: state 0 and every keyframe but the last (the replay's chain,
    ``sam2act_ms.data.replay.plan_episode``)."""
    return plan_episode(episode, int(episode.meta.get("obs_every", 1)))[0]


def trim_to_chain(episode: Episode, cameras: Sequence[str] | None = None) -> Episode:
    """A copy of ``episode`` whose observations are only the chain's (and only ``cameras``, agent qpos and the
    camera keys the policy reads, when ``cameras`` is given): what ``eval.open_loop.offline_metrics`` needs, a
    fraction of the memory of all rendered states."""
    chain = chain_frames(episode)
    rows = np.searchsorted(episode.frame_index, chain)
    rendered = rows < len(episode.frame_index)
    rendered[rendered] = episode.frame_index[rows[rendered]] == chain[rendered]
    if not rendered.all():
        raise ValueError(f"{episode.trajectory.env_id} seed {episode.seed}: chain states {chain[~rendered].tolist()} "
                         "were not rendered")
    obs = episode.observations
    if cameras is not None:
        missing = [c for c in cameras if c not in obs.get("sensor_data", {})]
        if missing:
            raise KeyError(f"{episode.trajectory.env_id} seed {episode.seed}: cameras {missing} were not recorded; "
                           f"the demos have {sorted(obs.get('sensor_data', {}))}")
        tree: dict = {"agent": {"qpos": obs["agent"]["qpos"]}}
        for group, keys in OBS_CAMERA_KEYS.items():
            tree[group] = {cam: {k: obs[group][cam][k] for k in keys} for cam in cameras}
        obs = tree
    return dataclasses.replace(episode, frame_index=chain, observations=map_nested(obs, lambda x: x[rows]))


def load_eval_episodes(root: str | Path, tasks: Sequence[str], max_episodes: int | None = None,
                       cameras: Sequence[str] | None = None, progress: bool = False) -> list[Episode]:
    """The committed successful episodes of every task under ``root`` (``<root>/<task>/episodes``), the first
    ``max_episodes`` per task by seed, trimmed to their chains (``trim_to_chain``). A task without episodes raises
    MissingInputError (a FileNotFoundError)."""
    root = Path(root)
    episodes: list[Episode] = []
    for task in tasks:
        folder = root / task / EPISODES_DIRNAME
        if not folder.is_dir():
            raise MissingInputError(f"{folder} does not exist; generate held-out demos with `python -m tasks.generate "
                                    f"tasks={task} seed_start=S out={root}` (S: {VALIDATION_SEED_START} for a "
                                    f"training run's data.eval_demos, {TEST_SEED_START} for test demos)")
        found = 0
        for episode in tqdm(iter_episodes(root / task), desc=f"load {task}", unit="episode", disable=not progress,
                            total=max_episodes):
            episodes.append(trim_to_chain(episode, cameras))
            memory_fields(episodes[-1])  # refuse an episode whose memory-decision fields do not fit, before any step
            found += 1
            if max_episodes is not None and found >= max_episodes:
                break
        if not found:
            raise MissingInputError(f"{folder} holds no committed successful episode")
    return episodes


def batched_observation(obs: Mapping[str, Any]) -> dict:
    """A stored observation (``Episode.observation(t)``, leaves without a batch dim) -> CPU torch tensors with batch
    dim 1, as ``env.get_obs()`` of a ManiSkill env with one sub-env returns them."""
    return map_nested(dict(obs), lambda x: torch.as_tensor(np.asarray(x))[None])


def memory_fields(episode: Episode) -> tuple[np.ndarray, np.ndarray, int] | None:
    """-> (memory_decision (K,) bool, variation anchors (V, 3), variation), or None when no keyframe is marked a
    memory decision (``eval.open_loop.NO_DECISION``). Raises ValueError when the fields do not fit together."""
    flags = np.asarray(episode.keyframes.memory_decision, dtype=bool)
    if not flags.any():
        return None
    anchors = episode.meta.get("variation_anchors")
    variation = episode.meta.get("variation")
    where = f"{episode.trajectory.env_id} seed {episode.seed}"
    if anchors is None:
        raise ValueError(f"{where}: marks a memory decision but records no meta variation_anchors; regenerate the "
                         "demos with tasks.generate")
    anchors = np.asarray(anchors, dtype=np.float64)
    if flags.shape != (len(episode.keyframes),):
        raise ValueError(f"{where}: keyframes.memory_decision has shape {flags.shape}, expected "
                         f"({len(episode.keyframes)},)")
    if anchors.ndim != 2 or anchors.shape[1] != 3 or len(anchors) < 2:
        raise ValueError(f"{where}: meta variation_anchors has shape {anchors.shape}, expected (V >= 2, 3)")
    if variation is None or not 0 <= int(variation) < len(anchors):
        raise ValueError(f"{where}: meta variation {variation!r} is not an index into the {len(anchors)} variation "
                         "anchors")
    return flags, anchors, int(variation)


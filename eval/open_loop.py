"""Open-loop (teacher-forced) metrics: a policy fed the recorded keyframe-chain observations of held-out demos,
each step scored against the next keyframe. ``python -m eval.offline`` is the command that writes them as a report.

For every episode the policy (a ``sam2act_ms.models.protocol.KeyframePolicy``) is reset with the episode's seed and
fed the recorded observations of the episode's keyframe chain (state 0, k_0, ..., k_{K-2};
``sam2act_ms.data.replay``), each labelled with the next keyframe k_0, ..., k_{K-1}. The policy never acts, so every
step sees the demo's own observation (teacher forcing); SAM2Act+ keeps its memory along the chain as it does in
closed loop. Per task (``overall``) and per keyframe index (the position in the chain):

- ``coarse_cm`` / ``fine_cm``: distance of the coarse branch's point / the predicted position (the fine branch's
  point) to the label position, in cm: mean, median and the share within 1, 2 and 5 cm;
- ``rotation_deg``: the angle between the predicted and the label quaternion (sign-invariant): mean, median;
- ``gripper_acc`` / ``collision_acc``: the share of steps whose gripper-open / ignore-collision flag matches;
- ``memory_decision`` (per task, and per keyframe index): at the first keyframe of each episode marked
  ``keyframes.memory_decision`` (its target depends on the variation and it comes after the cue; the later ones
  are predicted from observations that already show where the arm went, which teacher forcing would hand even a
  memoryless policy) the decision is correct when the predicted
  position is nearer the label than any other variation's version of it, ``label + anchors[j] - anchors[v]``
  (``meta["variation_anchors"]``, v = ``meta["variation"]``); reported with its count and the chance level 1/V.
  An episode with a marked keyframe but without these fields is refused when it is loaded.

``offline_metrics(policy, episodes)`` computes the result dict (the trainer calls it every ``run.eval_every``
steps on ``data.eval_demos``); ``scalar_metrics`` flattens it to ``<task>/<metric>`` scalars.
"""
from __future__ import annotations

import dataclasses
from collections import defaultdict
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import torch
from tqdm import tqdm

from sam2act_ms.data.episode import Episode, map_nested
from sam2act_ms.data.episode_file import EPISODES_DIRNAME, iter_episodes
from sam2act_ms.data.replay import OBS_CAMERA_KEYS, plan_episode
from sam2act_ms.data.seeds import TEST_SEED_START, VALIDATION_SEED_START
from sam2act_ms.models.protocol import KeyframePolicy
from sam2act_ms.utils.cli import MissingInputError

THRESHOLDS_CM = (1, 2, 5)


# --------------------------------------------------------------------------------------------------- episodes
def chain_frames(episode: Episode) -> np.ndarray:
    """(K,) the states whose observations are fed: state 0 and every keyframe but the last (the replay's chain,
    ``sam2act_ms.data.replay.plan_episode``)."""
    return plan_episode(episode, int(episode.meta.get("obs_every", 1)))[0]


def trim_to_chain(episode: Episode, cameras: Sequence[str] | None = None) -> Episode:
    """A copy of ``episode`` whose observations are only the chain's (and only ``cameras``, agent qpos and the
    camera keys the policy reads, when ``cameras`` is given): what ``offline_metrics`` needs, a fraction of the
    memory of all rendered states."""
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
                                    f"--task {task} --seed-start S --out {root}` (S: {VALIDATION_SEED_START} for a "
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


# --------------------------------------------------------------------------------------------------- metrics
@dataclasses.dataclass
class StepResult:
    """One teacher-forced step: the observation at chain position ``index``, labelled with keyframe ``index``."""

    index: int
    coarse_cm: float  # nan when the policy has no coarse point
    fine_cm: float
    rotation_deg: float
    gripper_ok: bool
    collision_ok: bool
    memory_correct: bool | None  # None: not a memory-decision keyframe


def rotation_error_deg(q_pred: np.ndarray, q_label: np.ndarray) -> float:
    """The angle (degrees) of the rotation between two quaternions; q and -q are the same rotation."""
    a = np.asarray(q_pred, np.float64)
    b = np.asarray(q_label, np.float64)
    dot = abs(float(a @ b)) / max(float(np.linalg.norm(a) * np.linalg.norm(b)), 1e-12)
    return float(np.degrees(2.0 * np.arccos(min(dot, 1.0))))


NO_DECISION = "no keyframe is marked memory_decision"  # a task without a memory decision (e.g. The Colosseum's)


def memory_fields(episode: Episode) -> tuple[np.ndarray, np.ndarray, int] | None:
    """-> (memory_decision (K,) bool, variation anchors (V, 3), variation), or None when no keyframe is marked a
    memory decision (``NO_DECISION``). Raises ValueError when the fields do not fit together."""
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


def memory_decision_correct(prediction: np.ndarray, label: np.ndarray, anchors: np.ndarray, variation: int) -> bool:
    """Whether ``prediction`` (3,) is strictly nearer ``label`` (3,) than any other variation's version of it,
    ``label + anchors[j] - anchors[variation]``."""
    versions = label[None] + anchors - anchors[variation]
    distances = np.linalg.norm(versions - prediction[None], axis=-1)
    others = np.delete(distances, variation)
    return bool(distances[variation] < others.min())


def predict_step(policy: KeyframePolicy, obs: Mapping[str, Any], instruction: str
                 ) -> tuple[np.ndarray, np.ndarray, bool, bool, np.ndarray]:
    """``policy.predict_keyframe`` of the first sub-env, as numpy: fine position (3,), quaternion (4,), gripper
    open, ignore collision, coarse position (3,) (nan when the policy has no coarse point)."""
    p = policy.predict_keyframe(obs, instruction)

    def vector(x: torch.Tensor) -> np.ndarray:
        return x[0].detach().double().cpu().numpy()

    return (vector(p.position), vector(p.quaternion), bool(p.gripper_open[0]), bool(p.ignore_collision[0]),
            vector(p.coarse_position))


def episode_steps(policy: KeyframePolicy, episode: Episode, clear_memory_at_decision: bool = False
                  ) -> list[StepResult]:
    """``policy.reset(episode.seed)``, then one ``predict_keyframe`` per chain observation, in order -> the step
    results.

    ``clear_memory_at_decision``: empty the policy's memory (``clear_memory``: SAM2Act+'s bank) just before the
    memory decision, so the decision is made from the current observation alone. If it is still right, the policy
    reads the answer off the scene (e.g. an episode it has memorised), not off its memory."""
    instruction = episode.meta.get("instruction")
    if not instruction:
        raise ValueError(f"{episode.trajectory.env_id} seed {episode.seed}: the episode records no instruction")
    kf = episode.keyframes
    memory = memory_fields(episode)
    policy.reset(episode.seed)
    steps = []
    for i, t in enumerate(chain_frames(episode)):
        k = episode.next_keyframe(int(t))
        assert k == i, (k, i)  # the chain's i-th observation is labelled with keyframe i
        decision = memory is not None and k == int(np.argmax(memory[0]))
        if decision and clear_memory_at_decision:
            policy.clear_memory()
        position, quaternion, gripper, collision, coarse = predict_step(
            policy, batched_observation(episode.observation(int(t))), instruction)
        label = np.asarray(kf.tcp_pose[k], np.float64)
        correct = memory_decision_correct(position, label[:3], memory[1], memory[2]) if decision else None
        steps.append(StepResult(
            index=i, coarse_cm=float(np.linalg.norm(coarse - label[:3]) * 100),
            fine_cm=float(np.linalg.norm(position - label[:3]) * 100),
            rotation_deg=rotation_error_deg(quaternion, label[3:]),
            gripper_ok=gripper == bool(kf.gripper_open[k]), collision_ok=collision == bool(kf.ignore_collision[k]),
            memory_correct=correct))
    return steps


def _round(x: float) -> float:
    return round(float(x), 4)


def _distance_stats(values_cm: Sequence[float]) -> dict | None:
    a = np.asarray(values_cm, np.float64)
    if a.size == 0 or np.isnan(a).any():
        return None
    return {"mean": _round(a.mean()), "median": _round(np.median(a)),
            **{f"within_{c}cm": _round((a <= c).mean()) for c in THRESHOLDS_CM}}


def summarize_steps(steps: Sequence[StepResult]) -> dict:
    """Aggregate of some step results: count, coarse_cm / fine_cm / rotation_deg stats, gripper / collision
    accuracy, and the memory-decision accuracy over those steps that are memory decisions (None if none)."""
    rotation = np.asarray([s.rotation_deg for s in steps], np.float64)
    rotation_stats = {"mean": _round(rotation.mean()), "median": _round(np.median(rotation))} if len(steps) else None
    decisions = [s.memory_correct for s in steps if s.memory_correct is not None]
    return {
        "count": len(steps),
        "coarse_cm": _distance_stats([s.coarse_cm for s in steps]),
        "fine_cm": _distance_stats([s.fine_cm for s in steps]),
        "rotation_deg": rotation_stats,
        "gripper_acc": _round(np.mean([s.gripper_ok for s in steps])) if steps else None,
        "collision_acc": _round(np.mean([s.collision_ok for s in steps])) if steps else None,
        "memory_decision": ({"accuracy": _round(np.mean(decisions)), "count": len(decisions)} if decisions
                            else None),
    }


def _memory_summary(episodes: Sequence[Episode], steps: Sequence[list[StepResult]]) -> dict:
    usable, chance = 0, []
    for episode, episode_steps_ in zip(episodes, steps):
        fields = memory_fields(episode)
        if fields is None:
            continue
        usable += 1
        chance += [1.0 / len(fields[1])] * sum(s.memory_correct is not None for s in episode_steps_)
    decisions = [s.memory_correct for ep in steps for s in ep if s.memory_correct is not None]
    return {"accuracy": _round(np.mean(decisions)) if decisions else None, "correct": int(sum(decisions)),
            "count": len(decisions), "chance": _round(np.mean(chance)) if chance else None,
            "episodes": usable, "reason": None if decisions else NO_DECISION}


def offline_metrics(policy: KeyframePolicy, episodes: Iterable[Episode], progress: bool = False,
                    clear_memory_at_decision: bool = False) -> dict:
    """Teacher-forced metrics of ``policy`` on ``episodes`` (run in the given order, each from ``reset(seed)``; the
    observations are given on the CPU, the policy moves them where it computes) -> ``{"tasks": {task: {"episodes",
    "seeds", "overall", "per_keyframe", "memory_decision"}}}``; see the module docstring. The policy is left reset.
    ``clear_memory_at_decision``: see ``episode_steps`` (the policy must have a memory, ``has_memory``)."""
    if clear_memory_at_decision and not policy.has_memory:
        raise ValueError(f"clear_memory_at_decision: {type(policy).__name__} has no memory bank to clear "
                         "(a SAM2Act+ checkpoint has one)")
    episodes = list(episodes)
    by_task: dict[str, list[tuple[Episode, list[StepResult]]]] = defaultdict(list)
    for episode in tqdm(episodes, desc="offline", unit="episode", disable=not progress):
        by_task[episode.trajectory.env_id].append(
            (episode, episode_steps(policy, episode, clear_memory_at_decision)))
    policy.reset()
    results: dict[str, dict] = {}
    for task, runs in by_task.items():
        task_episodes, steps = [e for e, _ in runs], [s for _, s in runs]
        flat = [s for ep in steps for s in ep]
        length = max(len(ep) for ep in steps)
        per_keyframe = [{"index": i, **summarize_steps([s for s in flat if s.index == i])} for i in range(length)]
        overall = summarize_steps(flat)
        del overall["memory_decision"]  # the task-level block below has the count and chance
        results[task] = {"episodes": len(task_episodes), "seeds": [e.seed for e in task_episodes],
                         "overall": overall, "per_keyframe": per_keyframe,
                         "memory_decision": _memory_summary(task_episodes, steps)}
    return {"tasks": results}


def scalar_metrics(result: Mapping[str, Any]) -> dict[str, float]:
    """``offline_metrics``'s result -> flat ``<task>/<metric>`` scalars (what the trainer logs under ``eval/``):
    fine_cm_mean, fine_cm_median, within_1cm / within_2cm / within_5cm (fine), coarse_cm_median, coarse_within_2cm,
    rotation_deg_median, gripper_acc, collision_acc, memory_decision (when measured)."""
    out: dict[str, float] = {}
    for task, r in result["tasks"].items():
        o = r["overall"]
        values: dict[str, float | None] = {"gripper_acc": o["gripper_acc"], "collision_acc": o["collision_acc"],
                                           "memory_decision": r["memory_decision"]["accuracy"]}
        if o["fine_cm"]:
            values.update(fine_cm_mean=o["fine_cm"]["mean"], fine_cm_median=o["fine_cm"]["median"],
                          **{f"within_{c}cm": o["fine_cm"][f"within_{c}cm"] for c in THRESHOLDS_CM})
        if o["coarse_cm"]:
            values.update(coarse_cm_median=o["coarse_cm"]["median"], coarse_within_2cm=o["coarse_cm"]["within_2cm"])
        if o["rotation_deg"]:
            values["rotation_deg_median"] = o["rotation_deg"]["median"]
        out.update({f"{task}/{k}": float(v) for k, v in values.items() if v is not None})
    return out


__all__ = ["NO_DECISION", "THRESHOLDS_CM", "StepResult", "batched_observation", "chain_frames", "episode_steps",
           "load_eval_episodes", "memory_decision_correct", "memory_fields", "offline_metrics", "rotation_error_deg",
           "scalar_metrics", "summarize_steps", "trim_to_chain"]

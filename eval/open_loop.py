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
steps on ``data.eval_demos``, the episodes of ``eval.held_out_demos.load_eval_episodes``); ``scalar_metrics``
flattens it to ``<task>/<metric>`` scalars.
"""
from __future__ import annotations

import dataclasses
from collections import defaultdict
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from tqdm import tqdm

from eval.held_out_demos import batched_observation, chain_frames, memory_fields
from eval.prediction import predict_step
from sam2act_ms.data.episode import Episode
from sam2act_ms.models.protocol import KeyframePolicy

THRESHOLDS_CM = (1, 2, 5)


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


def memory_decision_correct(prediction: np.ndarray, label: np.ndarray, anchors: np.ndarray, variation: int) -> bool:
    """Whether ``prediction`` (3,) is strictly nearer ``label`` (3,) than any other variation's version of it,
    ``label + anchors[j] - anchors[variation]``."""
    versions = label[None] + anchors - anchors[variation]
    distances = np.linalg.norm(versions - prediction[None], axis=-1)
    others = np.delete(distances, variation)
    return bool(distances[variation] < others.min())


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



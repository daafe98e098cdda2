"""A demonstration episode in memory: the dense trajectory, its keyframes with their labels, the rendered observations.

``sam2act_ms.data.episode_file`` stores it on disk (one h5 + a json commit record per seed); the recorder
(``tasks.recording``) builds it, the replay and the evaluations read it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sam2act_ms.data.keyframes import KeyframeConfig, extract_keyframes, motion_flags, settle_gripper_keyframes

ARM_JOINTS = 7
"""Panda: qpos/qvel[:7] are the arm joints, [7:9] the fingers."""

NestedArrays = dict[str, Any]  # nested dict whose leaves are np.ndarray


@dataclass
class Trajectory:
    """Dense record of one demo: states 0..T and the T actions between them."""

    env_id: str
    reset_kwargs: dict
    """``{"seed": int, "options": dict}``: ``env.reset(**reset_kwargs)`` reproduces state 0."""
    control_mode: str
    control_freq: float
    actions: np.ndarray  # (T, A) float32
    env_states: NestedArrays  # leaves (T+1, ...)
    qpos: np.ndarray  # (T+1, Q)
    qvel: np.ndarray  # (T+1, Q)
    tcp_pose: np.ndarray  # (T+1, 7) xyz + wxyz
    gripper_open: np.ndarray  # (T+1,) bool: command in effect (state 0: measured finger opening)
    ignore_collision: np.ndarray  # (T,) bool
    memory_decision: np.ndarray  # (T,) bool: the motion's goal depends on the variation (after the cue)
    terminated: np.ndarray  # (T,) bool
    truncated: np.ndarray  # (T,) bool
    info: dict[str, np.ndarray] = field(default_factory=dict)  # (T+1,) each

    @property
    def num_steps(self) -> int:
        return len(self.actions)

    @property
    def seed(self) -> int:
        return int(self.reset_kwargs["seed"])

    def state(self, t: int) -> NestedArrays:
        """``env_states`` at state ``t`` with the batch dim restored, ready for ``set_state_dict``."""
        if not 0 <= t <= self.num_steps:
            raise IndexError(f"state index {t} out of range 0..{self.num_steps}")
        return map_nested(self.env_states, lambda x: x[t][None])


@dataclass
class Keyframes:
    """Keyframes of one episode and the label seen from each of them."""

    index: np.ndarray  # (K,) int64 state indices
    tcp_pose: np.ndarray  # (K, 7)
    gripper_open: np.ndarray  # (K,) bool
    qpos: np.ndarray  # (K, Q)
    ignore_collision: np.ndarray  # (K,) bool, of the motion that reaches the keyframe
    memory_decision: np.ndarray  # (K,) bool: the motion that reaches it depends on the variation, after the cue
    target_pose: np.ndarray  # (K, 7): tcp pose of keyframe k+1; the last keyframe repeats its own
    target_gripper_open: np.ndarray  # (K,)
    target_ignore_collision: np.ndarray  # (K,)

    @classmethod
    def from_trajectory(cls, traj: Trajectory, config: KeyframeConfig = KeyframeConfig()) -> "Keyframes":
        index = extract_keyframes(traj.qvel[:, :ARM_JOINTS], traj.gripper_open, traj.tcp_pose, traj.control_freq, config)
        if len(index) == 0:
            raise ValueError(f"trajectory of seed {traj.seed} has no actions, hence no keyframes")
        arm_targets = traj.actions[:, :ARM_JOINTS]
        index = settle_gripper_keyframes(index, traj.gripper_open, arm_targets)
        ignore = motion_flags(index, traj.ignore_collision, arm_targets, traj.gripper_open)
        nxt = np.minimum(np.arange(len(index)) + 1, len(index) - 1)
        return cls(
            index=index,
            tcp_pose=traj.tcp_pose[index],
            gripper_open=traj.gripper_open[index],
            qpos=traj.qpos[index],
            ignore_collision=ignore,
            memory_decision=motion_flags(index, traj.memory_decision, arm_targets, traj.gripper_open),
            target_pose=traj.tcp_pose[index[nxt]],
            target_gripper_open=traj.gripper_open[index[nxt]],
            target_ignore_collision=ignore[nxt],
        )

    def __len__(self) -> int:
        return len(self.index)


@dataclass
class Episode:
    trajectory: Trajectory
    keyframes: Keyframes
    frame_index: np.ndarray  # (F,) int64 rendered states, increasing
    observations: NestedArrays  # leaves (F, ...); empty when loaded without observations
    success: bool
    meta: dict = field(default_factory=dict)
    """generation facts: variation, instruction, obs_every, cameras, env kwargs, seconds."""

    @property
    def seed(self) -> int:
        return self.trajectory.seed

    def observation(self, t: int) -> NestedArrays:
        """Rendered observation of state ``t`` (leaves without the frame dim)."""
        pos = np.searchsorted(self.frame_index, t)
        if pos >= len(self.frame_index) or self.frame_index[pos] != t:
            raise KeyError(f"state {t} was not rendered; rendered states: {self.frame_index.tolist()}")
        if not self.observations:
            raise KeyError("episode was loaded with load_observations=False")
        return map_nested(self.observations, lambda x: x[pos])

    def next_keyframe(self, t: int) -> int | None:
        """Position in ``keyframes`` of the first keyframe after state ``t`` (the label for an obs at t)."""
        pos = int(np.searchsorted(self.keyframes.index, t, side="right"))
        return pos if pos < len(self.keyframes) else None


def map_nested(tree: NestedArrays, fn) -> NestedArrays:
    return {k: map_nested(v, fn) if isinstance(v, dict) else fn(v) for k, v in tree.items()}


def stack_nested(trees: list[NestedArrays]) -> NestedArrays:
    """List of equally shaped nested dicts -> one nested dict with a new leading dim."""
    first = trees[0]
    out: NestedArrays = {}
    for k, v in first.items():
        if isinstance(v, dict):
            out[k] = stack_nested([t[k] for t in trees])
        else:
            out[k] = np.stack([np.asarray(t[k]) for t in trees])
    return out


__all__ = ["ARM_JOINTS", "Episode", "Keyframes", "NestedArrays", "Trajectory", "map_nested", "stack_nested"]

"""Keyframe discovery on dense demonstrations (the PerAct/RVT heuristic, re-derived for motion-planned demos).

A dense demo is a sequence of states ``0..T`` (state 0 after reset, state ``t`` after ``t`` actions).
Candidate keyframes, in ``1..T``:

* every gripper toggle: the first state under a new gripper command;
* every arm stop: the first state of a still period (all arm joint speeds within ``joint_velocity_tol``)
  if the arm moved since the previous keyframe and the previous stop is more than ``refractory_s`` ago.
  A still period that holds a toggle or the last state is represented by those instead (the arm waits
  there while the gripper acts, or the episode ends there);
* the last state.

Then a candidate is merged into the next one (dropped) when the TCP stays within ``same_pose_m`` and
``same_pose_deg`` of it all the way there, and the two carry the same label otherwise: the first is a
stop (the arm only settled, e.g. after a contact made it twitch), or both have the same gripper state
(e.g. a release followed by the end of the demo). Finally, as in PerAct, a keyframe directly before
the last one is dropped.

Compared with PerAct/RVT's ``keypoint_discovery`` (stop = speeds within 0.1, gripper unchanged on the
neighbouring frames, a 4-frame buffer, plus toggles and the last frame), these rules remove the
keyframes whose label repeats the previous pose: at the start state of a demo, while a gripper acts or
the arm settles, and at the end. PerAct tuned 0.1 rad/s and 4 frames for RLBench at 20 Hz; ManiSkill's
Panda tabletop tasks also control at 20 Hz (``env.unwrapped.control_freq``). The refractory period is
given in seconds and converted with ``control_freq``. The same-pose tolerances are about the resolution
of an RVT-style policy (a few millimetres per heatmap pixel, 5 degree rotation bins).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class KeyframeConfig:
    joint_velocity_tol: float = 0.1
    """rad/s; the arm is still when every arm joint is slower than this."""
    refractory_s: float = 0.2
    """seconds after a stop keyframe during which no new stop is taken (4 frames at 20 Hz)."""
    same_pose_m: float = 0.01
    """TCP translation (m) below which two keyframes count as the same pose."""
    same_pose_deg: float = 5.0
    """TCP rotation (degrees) below which two keyframes count as the same pose."""


def _rotation_deg(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Angles (degrees) between unit quaternions ``q`` (N, 4) and ``q_ref`` (4,), wxyz or xyzw alike."""
    cos_half = np.clip(np.abs(q @ q_ref), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(cos_half))


def extract_keyframes(
    joint_velocities: np.ndarray,
    gripper_open: np.ndarray,
    tcp_pose: np.ndarray,
    control_freq: float,
    config: KeyframeConfig = KeyframeConfig(),
) -> np.ndarray:
    """Keyframe state indices of one dense demo.

    Args:
        joint_velocities: (T+1, J) arm joint velocities per state (gripper joints left out).
        gripper_open: (T+1,) bool, the gripper command in effect at each state.
        tcp_pose: (T+1, 7) TCP position + quaternion (wxyz) per state.
        control_freq: control steps per second of the demo.
    Returns:
        (K,) int64 strictly increasing indices in ``1..T``; ends with ``T`` when ``T >= 1``.
    """
    joint_velocities = np.asarray(joint_velocities, dtype=np.float64)
    gripper_open = np.asarray(gripper_open).astype(bool)
    tcp_pose = np.asarray(tcp_pose, dtype=np.float64)
    num_states = len(gripper_open)
    if joint_velocities.ndim != 2 or gripper_open.shape != (num_states,) or tcp_pose.shape != (num_states, 7):
        raise ValueError(
            f"expected joint_velocities (T+1, J), gripper_open (T+1,) and tcp_pose (T+1, 7), got "
            f"{joint_velocities.shape}, {gripper_open.shape} and {tcp_pose.shape}"
        )
    if len(joint_velocities) != num_states:
        raise ValueError(f"joint_velocities has {len(joint_velocities)} states, gripper_open {num_states}")
    if control_freq <= 0:
        raise ValueError(f"control_freq must be > 0, got {control_freq}")
    last = num_states - 1
    refractory_frames = int(round(config.refractory_s * control_freq))
    still = np.all(np.abs(joint_velocities) <= config.joint_velocity_tol, axis=1)
    toggled = np.zeros(num_states, dtype=bool)
    toggled[1:] = gripper_open[1:] != gripper_open[:-1]

    candidates: list[int] = []
    stops: set[int] = set()
    last_stop = -refractory_frames - 1
    moved = False
    i = 1
    while i <= last:
        if not still[i]:
            moved = True
            if toggled[i] or i == last:
                candidates.append(i)
                moved = False
            i += 1
            continue
        end = i  # still period i..end
        while end < last and still[end + 1]:
            end += 1
        events = [j for j in range(i, end + 1) if toggled[j] or j == last]
        if not events and moved and i - last_stop > refractory_frames:
            events = [i]
            stops.add(i)
            last_stop = i
        if events:
            candidates.extend(events)
            moved = False
        i = end + 1

    def same_pose_until(a: int, b: int) -> bool:
        path = tcp_pose[a : b + 1]
        translation = np.linalg.norm(path[:, :3] - tcp_pose[a, :3], axis=1).max()
        rotation = _rotation_deg(path[:, 3:], tcp_pose[a, 3:]).max()
        return bool(translation <= config.same_pose_m and rotation <= config.same_pose_deg)

    keyframes: list[int] = []
    for b in candidates:
        while keyframes and (
            (keyframes[-1] in stops or gripper_open[keyframes[-1]] == gripper_open[b])
            and same_pose_until(keyframes[-1], b)
        ):
            keyframes.pop()
        keyframes.append(b)
    if len(keyframes) > 1 and keyframes[-2] == keyframes[-1] - 1:
        keyframes.pop(-2)
    return np.asarray(keyframes, dtype=np.int64)


def settle_gripper_keyframes(keyframes: np.ndarray, gripper_open: np.ndarray, arm_targets: np.ndarray) -> np.ndarray:
    """Move each gripper-toggle keyframe to the state where the gripper action has run its course.

    A toggle keyframe is first found at the first state under the new gripper command, one control step after
    it: the fingers are still moving there. While the gripper acts, the demonstrator holds the arm's joint target;
    the keyframe becomes the last state of that hold (the state the next motion starts from, and what an executor
    that moves, then actuates the gripper, then observes, sees). A toggle whose hold reaches the next keyframe
    merges into it.

    Args:
        keyframes: (K,) increasing state indices in ``1..T``.
        gripper_open: (T+1,) bool, the gripper command in effect at each state.
        arm_targets: (T, J) the arm part of each action (``pd_joint_pos`` targets).
    Returns:
        (K',) increasing state indices, K' <= K.
    """
    keyframes = np.asarray(keyframes, dtype=np.int64)
    gripper_open = np.asarray(gripper_open).astype(bool)
    arm_targets = np.asarray(arm_targets)
    num_steps = len(arm_targets)
    settled: list[int] = []
    for i, k in enumerate(keyframes.tolist()):
        if k >= 1 and gripper_open[k] != gripper_open[k - 1]:
            hold = arm_targets[k - 1]
            while (k < num_steps and gripper_open[k + 1] == gripper_open[k]
                   and np.array_equal(arm_targets[k], hold)):
                k += 1
            if i + 1 < len(keyframes) and k >= keyframes[i + 1]:
                continue  # the next keyframe comes while the gripper still acts: it stands for both
        settled.append(k)
    return np.asarray(settled, dtype=np.int64)


def motion_flags(keyframes: np.ndarray, flags: np.ndarray, arm_targets: np.ndarray,
                 gripper_open: np.ndarray) -> np.ndarray:
    """A per-action annotation (such as the ignore-collision flag) of the arm motion that reaches each keyframe.

    ``flags`` holds one value per action (T,); action ``t`` leads from state ``t`` to ``t + 1``. The motion that
    reaches keyframe ``k`` is the last action before ``k`` that changes the arm's joint target under an unchanged
    gripper command: the gripper actions (which hold the arm where it is) and the holds after a motion carry no
    motion of their own. ``arm_targets`` (T, J) are the arm parts of the actions, ``gripper_open`` (T+1,) the
    gripper command in effect at each state (action ``t`` sets the one of state ``t + 1``).
    Returns (K,) bool.
    """
    keyframes = np.asarray(keyframes, dtype=np.int64)
    flags = np.asarray(flags).astype(bool)
    arm_targets = np.asarray(arm_targets)
    if len(keyframes) and (keyframes.min() < 1 or keyframes.max() > len(flags)):
        raise ValueError(f"keyframes must lie in 1..{len(flags)} (one flag per action), got {keyframes.tolist()}")
    if len(arm_targets) != len(flags):
        raise ValueError(f"got {len(flags)} flags for {len(arm_targets)} actions")
    gripper_open = np.asarray(gripper_open).astype(bool)
    moves = np.ones(len(flags), dtype=bool)
    moves[1:] = np.any(arm_targets[1:] != arm_targets[:-1], axis=1) & (gripper_open[2:] == gripper_open[1:-1])
    motion_steps = np.flatnonzero(moves)
    # The last motion step before each keyframe (action 0 always counts as one).
    last = motion_steps[np.searchsorted(motion_steps, keyframes, side="left") - 1]
    return flags[last]

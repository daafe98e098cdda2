"""Keyframe discovery on dense demonstrations (the PerAct/RVT heuristic, re-derived for motion-planned demos).

A dense demo is a sequence of states ``0..T`` (state 0 after reset, state ``t`` after ``t`` actions).
Keyframes are, in ``1..T``:

* every gripper toggle: the first state under a new gripper command;
* every arm stop: the first state of a still period (all arm joint speeds within ``joint_velocity_tol``)
  if the arm moved since the previous keyframe and the previous stop is more than ``refractory_s`` ago.
  A still period that holds a toggle or the last state is represented by those instead (the arm waits
  there while the gripper acts, or the episode ends there);
* the last state. A keyframe directly before it is dropped.

Compared with PerAct/RVT's ``keypoint_discovery`` (stop = speeds within 0.1, gripper unchanged on the
neighbouring frames, a 4-frame buffer, plus toggles and the last frame; drop the keyframe before the
last), the "moved since" and "still period" rules remove the keyframes it finds where the arm never
left the previous pose: the start state of a demo, and the repeats while a gripper closes or the robot
holds still at the end. PerAct tuned 0.1 rad/s and 4 frames for RLBench at 20 Hz; ManiSkill's Panda
tabletop tasks also control at 20 Hz (``env.unwrapped.control_freq``). The refractory period is given in
seconds and converted with ``control_freq``.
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


def extract_keyframes(
    joint_velocities: np.ndarray,
    gripper_open: np.ndarray,
    control_freq: float,
    config: KeyframeConfig = KeyframeConfig(),
) -> np.ndarray:
    """Keyframe state indices of one dense demo.

    Args:
        joint_velocities: (T+1, J) arm joint velocities per state (gripper joints left out).
        gripper_open: (T+1,) bool, the gripper command in effect at each state.
        control_freq: control steps per second of the demo.
    Returns:
        (K,) int64 strictly increasing indices in ``1..T``; ends with ``T`` when ``T >= 1``.
    """
    joint_velocities = np.asarray(joint_velocities, dtype=np.float64)
    gripper_open = np.asarray(gripper_open).astype(bool)
    if joint_velocities.ndim != 2 or gripper_open.shape != (joint_velocities.shape[0],):
        raise ValueError(
            f"expected joint_velocities (T+1, J) and gripper_open (T+1,), got {joint_velocities.shape} "
            f"and {gripper_open.shape}"
        )
    if control_freq <= 0:
        raise ValueError(f"control_freq must be > 0, got {control_freq}")
    last = len(gripper_open) - 1
    refractory_frames = int(round(config.refractory_s * control_freq))
    still = np.all(np.abs(joint_velocities) <= config.joint_velocity_tol, axis=1)
    toggled = np.zeros(last + 1, dtype=bool)
    toggled[1:] = gripper_open[1:] != gripper_open[:-1]

    keyframes: list[int] = []
    last_stop = -refractory_frames - 1
    moved = False
    i = 1
    while i <= last:
        if not still[i]:
            moved = True
            if toggled[i] or i == last:
                keyframes.append(i)
                moved = False
            i += 1
            continue
        end = i  # still period i..end
        while end < last and still[end + 1]:
            end += 1
        events = [j for j in range(i, end + 1) if toggled[j] or j == last]
        if not events and moved and i - last_stop > refractory_frames:
            events = [i]
            last_stop = i
        if events:
            keyframes.extend(events)
            moved = False
        i = end + 1
    if len(keyframes) > 1 and keyframes[-2] == keyframes[-1] - 1:
        keyframes.pop(-2)
    return np.asarray(keyframes, dtype=np.int64)


def keyframe_ignore_collision(keyframes: np.ndarray, ignore_collision: np.ndarray) -> np.ndarray:
    """Ignore-collision flag of the motion that reaches each keyframe.

    ``ignore_collision`` holds one flag per action (T,); action ``t`` leads from state ``t`` to ``t + 1``,
    so keyframe ``k`` takes the flag of the frame before it, ``ignore_collision[k - 1]``.
    Returns (K,) bool.
    """
    keyframes = np.asarray(keyframes, dtype=np.int64)
    ignore_collision = np.asarray(ignore_collision).astype(bool)
    if len(keyframes) and (keyframes.min() < 1 or keyframes.max() > len(ignore_collision)):
        raise ValueError(
            f"keyframes must lie in 1..{len(ignore_collision)} (one flag per action), got {keyframes.tolist()}"
        )
    return ignore_collision[keyframes - 1]

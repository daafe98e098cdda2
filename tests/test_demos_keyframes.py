"""Keyframe discovery on synthetic dense demos (no simulator)."""
from __future__ import annotations

import numpy as np
import pytest

from sam2act_ms.data.episode import Keyframes, Trajectory
from sam2act_ms.data.keyframes import KeyframeConfig, extract_keyframes, motion_flags, settle_gripper_keyframes

FREQ = 20.0


def _segment(n: int, peak: float = 1.0) -> np.ndarray:
    """Arm speed of one planned motion: zero at both ends, bell-shaped in between (n frames)."""
    return peak * np.sin(np.linspace(0.0, np.pi, n + 2)[1:-1])


def _synthetic_demo():
    """reach (moves) -> still; descend -> still while the gripper closes; carry -> still (end).

    Returns speeds (T+1,), gripper_open (T+1,), and the expected keyframes.
    """
    speed = [0.0, 0.0]  # robot resting after reset: no keyframe here
    gripper = [True, True]
    speed += list(_segment(20))  # reach
    reach_stop = len(speed)
    speed += [0.0] * 3
    speed += list(_segment(15))  # descend
    speed += [0.0] * 2  # arrives and settles ...
    close_at = len(speed)
    speed += [0.0] * 6  # ... while the gripper closes: one keyframe, the toggle
    gripper += [True] * (close_at - len(gripper)) + [False] * 6
    speed += list(_segment(25))  # carry
    carry_stop = len(speed)
    speed += [0.0] * 5  # holds still until the end: represented by the last state
    gripper += [False] * (len(speed) - len(gripper))
    expected = [reach_stop, close_at, len(speed) - 1]
    return np.array(speed), np.array(gripper), expected, carry_stop


def _velocities(speed: np.ndarray) -> np.ndarray:
    """(T+1, 7) joint velocities whose largest magnitude is ``speed``; signs alternate per joint."""
    return np.outer(speed, [1.0, -0.5, 0.3, -1.0, 0.2, 0.7, -0.1])


def _tcp(speed: np.ndarray, metres_per_rad: float = 0.5) -> np.ndarray:
    """(T+1, 7) TCP poses moving along x as the joints turn at ``speed`` (rad/s, 20 Hz), fixed orientation."""
    pose = np.zeros((len(speed), 7))
    pose[:, 0] = metres_per_rad * np.cumsum(speed) / FREQ
    pose[:, 3] = 1.0
    return pose


def _keyframes(speed, gripper, freq: float = FREQ, **config) -> list[int]:
    speed = np.asarray(speed, dtype=float)
    return extract_keyframes(_velocities(speed), np.asarray(gripper), _tcp(speed), freq, KeyframeConfig(**config)).tolist()


def test_toggles_stops_and_end_are_found_once_each():
    speed, gripper, expected, _ = _synthetic_demo()
    assert _keyframes(speed, gripper) == expected


def test_slow_decelerations_count_as_stops_below_the_tolerance_only():
    speed, gripper, _, _ = _synthetic_demo()
    # A tolerance below every still frame's speed (here 0) cannot find a stop: only toggle and end remain.
    keyframes = _keyframes(speed, gripper, joint_velocity_tol=-1.0)
    assert keyframes == [int(np.argmax(gripper != gripper[0])), len(speed) - 1]


def test_stop_needs_motion_since_the_previous_keyframe():
    speed = np.zeros(30)
    gripper = np.ones(30, dtype=bool)
    assert _keyframes(speed, gripper) == [29]


def test_refractory_period_merges_jitter_around_a_stop():
    # moving, a 1-frame dip below the tolerance, a short twitch and stop 3 frames later, a real move and
    # stop, a last move to the end.
    speed = np.array([0, 0.5, 0.6, 0.05, 0.2, 0.3, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0])
    gripper = np.ones(len(speed), dtype=bool)
    assert _keyframes(speed, gripper) == [3, 10, 15]  # 6 is within 0.2 s (4 frames) of the stop at 3
    assert _keyframes(speed, gripper, refractory_s=0.0) == [3, 6, 10, 15]


def test_refractory_period_scales_with_control_frequency():
    speed = np.array([0, 0.5, 0.05, 0.3, 0.3, 0.3, 0.0, 0.5, 0.5, 0.0, 0.0])
    gripper = np.ones(len(speed), dtype=bool)
    # 0.2 s is 4 frames at 20 Hz (the stop at 6 is blocked) but 2 frames at 10 Hz (it counts).
    assert 6 not in _keyframes(speed, gripper, 20.0)
    assert 6 in _keyframes(speed, gripper, 10.0)


def test_keyframe_directly_before_the_last_one_is_dropped():
    speed = np.array([0, 0.5, 0.5, 0.5, 0.0, 0.0])
    gripper = np.array([True, True, True, True, True, False])  # toggle at the last state
    gripper_earlier = np.array([True, True, True, True, False, False])  # toggle one before the last
    assert _keyframes(speed, gripper) == [5]
    assert _keyframes(speed, gripper_earlier) == [5]


def test_toggle_while_moving_is_a_keyframe():
    speed = np.array([0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.0, 0.0])
    gripper = np.array([True, True, True, False, False, False, False, False])
    assert _keyframes(speed, gripper) == [3, 7]


def test_a_stop_followed_by_a_twitch_merges_into_the_next_keyframe_at_the_same_pose():
    # arrive and stop at 6, a contact makes the arm twitch (7 mm) and settle, then the gripper opens at 14.
    speed = [0, 0.5, 0.8, 0.8, 0.5, 0.2, 0.0, 0.0, 0.0, 0.15, 0.15, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 0.0, 0.0]
    gripper = [False] * 14 + [True] * 8
    assert _keyframes(speed, gripper) == [14, 21]
    # A real move (here 5 cm) between the stop and the toggle keeps both.
    assert _keyframes(speed, gripper, same_pose_m=0.005) == [6, 14, 21]


def test_a_release_followed_by_waiting_until_the_end_is_one_keyframe():
    speed = [0, 0.5, 0.8, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    gripper = [False] * 5 + [True] * 5  # release at 5, the demo ends at 9 without moving
    assert _keyframes(speed, gripper) == [9]
    regrasp = [False] * 5 + [True] * 3 + [False] * 2  # open at 5, close again at 8: both are actions
    assert _keyframes(speed, regrasp) == [5, 9]  # the re-close is carried by the last state (closed)


def _arm_targets(speed: np.ndarray) -> np.ndarray:
    """(T, 7) pd_joint_pos targets of a demo whose arm moves at ``speed``: action t's target is state t+1's pose
    (constant while the arm holds, e.g. during a gripper action)."""
    return np.outer(np.cumsum(speed)[1:], np.ones(7))


def test_a_gripper_keyframe_is_the_state_after_the_gripper_has_acted():
    speed, gripper, expected, _ = _synthetic_demo()
    close_at = expected[1]
    settled = settle_gripper_keyframes(np.array(expected), gripper, _arm_targets(speed)).tolist()
    # The arm holds for the 6 gripper actions close_at-1 .. close_at+4; the carry starts from state close_at+5.
    assert settled == [expected[0], close_at + 5, expected[2]]
    # A hold that runs into the next keyframe merges the toggle into it (a release at the end of a demo).
    end = len(speed) - 1
    assert settle_gripper_keyframes(np.array([close_at, end]), gripper, np.zeros((end, 7))).tolist() == [end]


def test_a_keyframe_takes_the_flag_of_the_motion_that_reaches_it():
    # actions 0-4 move the arm (flag True: a grasp approach), 5-10 close the gripper holding a target just off the
    # last one (the measured pose), 11-14 move again (flag False).
    targets = np.r_[np.arange(1, 6), [5.001] * 6, np.arange(7, 11)][:, None] * np.ones((1, 7))
    gripper = np.array([True] * 6 + [False] * 10)  # action 5 closes (state 6 onwards)
    flags = np.array([True] * 5 + [False] * 10)
    assert motion_flags(np.array([5, 11, 15]), flags, targets, gripper).tolist() == [True, True, False]
    with pytest.raises(ValueError, match="keyframes must lie in 1..15"):
        motion_flags(np.array([0, 3]), flags, targets, gripper)


def test_bad_shapes_and_frequency_are_rejected():
    with pytest.raises(ValueError, match="expected joint_velocities"):
        extract_keyframes(np.zeros((10, 7)), np.ones(9, dtype=bool), np.zeros((10, 7)), FREQ)
    with pytest.raises(ValueError, match="expected joint_velocities"):
        extract_keyframes(np.zeros((10, 7)), np.ones(10, dtype=bool), np.zeros((10, 3)), FREQ)
    with pytest.raises(ValueError, match="control_freq must be > 0"):
        extract_keyframes(np.zeros((10, 7)), np.ones(10, dtype=bool), np.zeros((10, 7)), 0.0)


def test_keyframe_labels_point_at_the_next_keyframe():
    speed, gripper, expected, _ = _synthetic_demo()
    num_states = len(speed)
    qpos = np.zeros((num_states, 9), np.float32)
    qvel = np.zeros((num_states, 9), np.float32)
    qvel[:, :7] = _velocities(speed)
    tcp = np.zeros((num_states, 7), np.float32)
    tcp[:, 0] = np.arange(num_states)  # x encodes the state index
    tcp[:, 3] = 1.0
    ignore = np.zeros(num_states - 1, dtype=bool)
    ignore[expected[0] + 3:expected[1]] = True  # the descent (and the holds before the gripper closes)
    memory = np.zeros(num_states - 1, dtype=bool)
    memory[expected[1] + 5:] = True  # the carry goes somewhere that depends on the variation
    actions = np.c_[_arm_targets(speed), np.where(gripper[1:], 1.0, -1.0)].astype(np.float32)
    traj = Trajectory(
        env_id="Synthetic-v0", reset_kwargs={"seed": 0, "options": {}}, control_mode="pd_joint_pos",
        control_freq=FREQ, actions=actions, env_states={},
        qpos=qpos, qvel=qvel, tcp_pose=tcp, gripper_open=gripper, ignore_collision=ignore, memory_decision=memory,
        terminated=np.zeros(num_states - 1, bool), truncated=np.zeros(num_states - 1, bool),
    )
    kf = Keyframes.from_trajectory(traj)
    expected = [expected[0], expected[1] + 5, expected[2]]  # the toggle settles after the gripper's 6 actions
    assert kf.index.tolist() == expected
    assert kf.tcp_pose[:, 0].tolist() == expected
    assert kf.target_pose[:, 0].tolist() == expected[1:] + expected[-1:]
    assert kf.ignore_collision.tolist() == [False, True, False]
    assert kf.target_ignore_collision.tolist() == [True, False, False]
    assert kf.memory_decision.tolist() == [False, False, True]
    assert kf.gripper_open.tolist() == [True, False, False]
    assert kf.target_gripper_open.tolist() == [False, False, False]

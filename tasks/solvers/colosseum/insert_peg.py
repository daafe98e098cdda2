"""InsertOntoSquarePeg-v1: grasp the ring's nearest bar top-down, lift it above the spokes, turn the hand so that
the ring's sides run square to the spoke's, bring the ring (measured in the hand) over the named spoke, lower it onto
the spoke's top part and let it drop down the spoke.

The finger that holds the bar from inside the hole reaches 1.52 cm in from the bar, to 1.58 cm from the ring's
centre: over a spoke of 1.6 cm half width (up to 2.26 cm across a corner at the ring's random yaw) centred in the
hole, it landed on the spoke's top, which stopped the ring there, pushed it aside and tipped it off on release.
Squared to the spoke, and with its centre aimed half a finger tip beyond the spoke's axis (away from the grasped
bar), the ring has the spoke in the middle of the hole's free part, 7 mm clear of the finger and of the far bar.
"""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.insert_onto_square_peg import RING_INNER, RING_OUTER
from tasks.solvers.colosseum.common import horizontal, lower_and_release, np0, pick

CARRY_ABOVE = 0.05  # ring height above the spoke's top while it is carried over
RELEASE_BELOW_TOP = 0.02  # TCP below the spoke's top at release: the fingers' knuckles (2.4 cm up) stay above it
GRASP_BELOW_TOP = 0.008  # TCP below the ring's top face at the grasp
MIN_GRASP_HEIGHT = 0.012  # the finger tips reach below the TCP: keep them off the table
FINGER_TIP_DEPTH = 0.0152  # the Panda finger tip's extent along the closing axis, from its grip face


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    ring = task.ring
    centre = np0(ring.pose.p)
    rotation = _rotation(ring)
    scale = task.object_scale("ring")
    # Of the ring's four bars, grasp the one nearest the robot (-x), fingers closing across it.
    axes = [rotation[:, 0], rotation[:, 1], -rotation[:, 0], -rotation[:, 1]]
    out = min(axes, key=lambda a: a[0])
    bar = centre + out * (RING_OUTER + RING_INNER) / 2 * scale
    bar[2] = max(2 * bar[2] - GRASP_BELOW_TOP, MIN_GRASP_HEIGHT)
    top = np0(task.spoke_top())
    try:
        pick(arm, bar, out, lift=top[2] + CARRY_ABOVE - bar[2])
        turn = -_square_yaw(_rotation(ring))
        closing = _turned(out, turn)
        offset = _turned(np0(ring.pose.p) - np0(task.agent.tcp.pose.p), turn)  # the ring's centre, from the TCP
        aim = top[:2] - horizontal(offset)[:2] * FINGER_TIP_DEPTH / 2
        above = np.r_[aim - offset[:2], top[2] + CARRY_ABOVE - offset[2]]
        down = np.r_[above[:2], top[2] - RELEASE_BELOW_TOP]
        lower_and_release(arm, above, down, closing, carry_ignores_collision=False)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)


def _rotation(actor) -> np.ndarray:
    return actor.pose.to_transformation_matrix()[0, :3, :3].cpu().numpy()


def _square_yaw(rotation: np.ndarray) -> float:
    """The yaw (rad) of a square turned by ``rotation`` about z, relative to the world axes (the spokes stand
    square to them), in [-pi/4, pi/4)."""
    yaw = np.arctan2(rotation[1, 0], rotation[0, 0])
    return float((yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4)


def _turned(v: np.ndarray, angle: float) -> np.ndarray:
    """``v`` turned by ``angle`` (rad) about z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])

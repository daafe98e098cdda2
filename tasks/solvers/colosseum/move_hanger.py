"""MoveHanger-v1: come in over the hanger from the pole's free end, pinch the hanger's eye across the pole (top-down,
the fingers outside it), lift it off the pole's top, slide it out over the pole's free end, carry it in front of the
other pole, slide it on, set it down and let go."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.move_hanger import EYE_IN_HALF, HANG_DEPTH, POLE_LENGTH, POLE_RADIUS
from tasks.solvers.colosseum.common import HOVERS, execute_first_feasible_chain, np0, pick, release_and_back_off

OUT = 0.04  # the eye beyond the pole's free end while it is carried across
LIFT = EYE_IN_HALF[1] - POLE_RADIUS  # centres the pole in the eye
# From the rest pose the hand starts a few centimetres in front of the hanger's plane and below its eye; rising
# straight to the hover over the eye, it brushed the hanger and turned it on the pole (by about 30 degrees: the eye
# is loose round the pole), and the pinch then slipped. The hand first goes this far out along the pole from the
# hover, at its height, and comes in over the hanger from there.
CLEAR = 0.10


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    yaw = float(task.stand_yaw()[0])
    closing = np.array([-np.sin(yaw), np.cos(yaw), 0.0])  # across the poles, in the hanger's plane
    outward = np.array([-np.cos(yaw), -np.sin(yaw), 0.0])  # along the poles, from the board to their free ends
    grasp = np0(task.hanger.pose.p) - [0.0, 0.0, POLE_RADIUS]  # at the pole's axis height
    up = np.array([0.0, 0.0, LIFT])
    out = np0(task.pole_point(False, POLE_LENGTH + OUT)) + up
    across = np0(task.pole_point(True, POLE_LENGTH + OUT)) + up
    on = np0(task.pole_point(True, HANG_DEPTH)) + up
    try:
        arm.move(arm.top_down_pose(grasp + CLEAR * outward + [0.0, 0.0, HOVERS[0]], closing))
        pick(arm, grasp, closing, lift=LIFT)
        execute_first_feasible_chain(arm, [[arm.top_down_pose(p, closing) for p in (out, across, on, on - up)]],
                                     ignore_collision=(False, False, False, True))
        release_and_back_off(arm, on + [0.0, 0.0, 0.08], closing, settle_steps=10)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

"""BasketballInHoop-v1: pick the ball top-down, carry it over the ring's centre and let it drop through."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.solvers.colosseum.common import first_feasible_chain, hold, np0, pick

CLOSING = np.array([0.0, 1.0, 0.0])  # the hand, wide along its closing axis, then stays clear of the backboard
DROP_ABOVE = (0.10, 0.08, 0.13)  # TCP (ball centre) heights above the ring at release, tried in turn


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    try:
        ball, ring = np0(task.ball.pose.p), np0(task.ring_center())
        # Lift above the rim first, so that the carried ball clears the ring on its way over.
        pick(arm, ball, CLOSING, lift=ring[2] + DROP_ABOVE[0] - ball[2])
        # The ball can sit a little off the TCP (the fingers hold it only along their closing axis): aim the
        # ball, not the hand, at the ring's centre.
        offset = np0(task.ball.pose.p) - np0(task.agent.tcp.pose.p)
        offset[2] = 0.0
        (plan,) = first_feasible_chain(arm, [[arm.top_down_pose(ring - offset + [0.0, 0.0, h], CLOSING)]
                                             for h in DROP_ABOVE])
        arm.execute(plan)
        arm.open_gripper()
        hold(arm, 15)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

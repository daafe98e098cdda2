"""Hockey-v1: grasp the stick at its middle top-down, lower it across the shot just behind the ball, and sweep it
straight towards the middle of the net until the ball is 5 cm behind the mouth."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.hockey import GOAL_DEPTH, STICK_HALF
from tasks.solvers.colosseum.common import first_feasible_chain, hold, horizontal, np0, pick

GRASP_CLOSING = np.array([1.0, 0.0, 0.0])  # across the stick (it lies along y)
MIN_GRASP_HEIGHT = 0.014
BEHIND = 0.03  # gap between the lowered stick and the ball
SWEEP_HEIGHT = 0.004  # stick bottom above the table
CARRY = 0.12
INTO_NET = 0.05  # the ball's centre behind the mouth at the end of the sweep


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    stick, ball, mouth = np0(task.stick.pose.p), np0(task.ball.pose.p), np0(task.goal.pose.p)
    radius = float(ball[2])
    stick_half_x = STICK_HALF[0] * task.object_scale("stick")
    goal = mouth + [min(INTO_NET, GOAL_DEPTH * task.object_scale("goal") / 2), 0.0, 0.0]
    shot = horizontal(goal - ball)
    try:
        grasp = np.r_[stick[:2], max(stick[2], MIN_GRASP_HEIGHT)]
        pick(arm, grasp, GRASP_CLOSING, lift=CARRY - grasp[2])
        below = float(task.agent.tcp.pose.p[0, 2] - task.stick.pose.p[0, 2]) + STICK_HALF[2] * task.object_scale("stick")
        start = ball - (radius + BEHIND + stick_half_x) * shot
        end = goal - (radius + stick_half_x) * shot
        start[2] = end[2] = SWEEP_HEIGHT + below
        # The stick lies across the closing axis: close along the shot to hold it across the shot.
        chains = [[arm.top_down_pose(p, closing) for p in (start + [0.0, 0.0, CARRY], start, end, end + [0.0, 0.0, 0.08])]
                  for closing in (shot, -shot)]
        plans = first_feasible_chain(arm, chains)
        for k, plan in enumerate(plans):
            arm.execute(plan, ignore_collision=k in (1, 2))
        hold(arm, 10)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

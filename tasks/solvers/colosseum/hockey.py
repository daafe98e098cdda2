"""Hockey-v1: grasp the stick at its middle top-down, lower it across the shot just behind the ball, and sweep it
straight towards the middle of the net until the ball is 5 cm behind the mouth."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.hockey import GOAL_DEPTH, STICK_HALF
from tasks.solvers.colosseum.common import horizontal, np0, pick_stick, sweep_stick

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
        below = pick_stick(arm, stick, STICK_HALF[2] * task.object_scale("stick"), GRASP_CLOSING, MIN_GRASP_HEIGHT,
                           CARRY)
        start = ball - (radius + BEHIND + stick_half_x) * shot
        end = goal - (radius + stick_half_x) * shot
        start[2] = end[2] = SWEEP_HEIGHT + below
        sweep_stick(arm, start, end, shot, CARRY, settle_steps=10)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

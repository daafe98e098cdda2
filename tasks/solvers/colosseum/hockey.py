"""Hockey-v1: grasp the stick at its middle top-down, lower it across the shot just behind the ball, and sweep it
straight towards the middle of the net until the ball is 5 cm behind the mouth."""
from __future__ import annotations

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.hockey import GOAL_DEPTH, STICK_HALF
from tasks.solvers.colosseum.common import np0, push_with_stick

INTO_NET = 0.05  # the ball's centre behind the mouth at the end of the sweep


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    ball, mouth = np0(task.ball.pose.p), np0(task.goal.pose.p)
    goal = mouth + [min(INTO_NET, GOAL_DEPTH * task.object_scale("goal") / 2), 0.0, 0.0]
    try:
        push_with_stick(arm, STICK_HALF, ball, float(ball[2]), goal, settle_steps=10)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

"""ReachAndDrag-v1: grasp the stick at its middle top-down, turn it across the drag direction (cube to target),
lower it to the table just beyond the cube, and drag the cube in a straight line until its centre is over the
target's."""
from __future__ import annotations

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.reach_and_drag import STICK_HALF
from tasks.solvers.colosseum.common import np0, push_with_stick


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    cube, target = np0(task.cube.pose.p), np0(task.target_center())
    try:
        push_with_stick(arm, STICK_HALF, cube, float(cube[2]), target, settle_steps=5)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

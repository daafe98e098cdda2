"""MeatOnGrill-v1: pick the named meat top-down and set it down on the middle of the grate."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.solvers.colosseum.common import hold, np0, pick, place_down

# Across the drumstick (along y) and the steak's short side; the hand, wide along its closing axis, then stays
# clear of the grill beside the meat.
CLOSING = np.array([1.0, 0.0, 0.0])


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    meat = task.meat(int(task.variation[0]))
    try:
        p = np0(meat.pose.p)
        pick(arm, p, CLOSING)
        top = np0(task.grate_center())
        place_down(arm, top + [0.0, 0.0, p[2] + 0.005], CLOSING)
        hold(arm, 5)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

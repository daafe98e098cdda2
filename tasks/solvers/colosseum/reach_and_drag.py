"""ReachAndDrag-v1: grasp the stick at its middle top-down, turn it across the drag direction (cube to target),
lower it to the table just beyond the cube, and drag the cube in a straight line until its centre is over the
target's."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.reach_and_drag import STICK_HALF
from tasks.solvers.colosseum.common import horizontal, np0, pick_stick, sweep_stick

GRASP_CLOSING = np.array([1.0, 0.0, 0.0])  # across the stick (it lies along y)
MIN_GRASP_HEIGHT = 0.014
BEYOND = 0.03  # gap between the lowered stick and the cube's far face
DRAG_HEIGHT = 0.004  # stick bottom above the table while dragging
CARRY = 0.12


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    stick, cube, target = np0(task.stick.pose.p), np0(task.cube.pose.p), np0(task.target_center())
    cube_half = float(cube[2])
    stick_half_x = STICK_HALF[0] * task.object_scale("stick")
    drag = horizontal(target - cube)
    try:
        below = pick_stick(arm, stick, STICK_HALF[2] * task.object_scale("stick"), GRASP_CLOSING, MIN_GRASP_HEIGHT,
                           CARRY)
        start = cube - (cube_half + BEYOND + stick_half_x) * drag
        end = target - (cube_half + stick_half_x) * drag
        start[2] = end[2] = DRAG_HEIGHT + below
        sweep_stick(arm, start, end, drag, CARRY, settle_steps=5)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

"""OpenDrawer-v1: grasp the named drawer's handle from the front and pull it 20 cm open."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo

APPROACH = np.array([0.0, 1.0, 0.0])  # the drawers open towards -y: approach their handles along +y
CLOSING = np.array([0.0, 0.0, -1.0])  # fingers close vertically around the horizontal bar
PRE_GRASP = 0.08
PULL = 0.20


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    try:
        arm.open_gripper()
        handle = task.handle_position()[0].cpu().numpy()
        arm.move(arm.grasp_pose(APPROACH, CLOSING, handle - PRE_GRASP * APPROACH))
        arm.move(arm.grasp_pose(APPROACH, CLOSING, handle), ignore_collision=True)
        arm.close_gripper()
        arm.move(arm.grasp_pose(APPROACH, CLOSING, handle - PULL * APPROACH), ignore_collision=True)
        arm.open_gripper()
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

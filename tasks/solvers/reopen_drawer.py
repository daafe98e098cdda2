"""Scripted demonstrator for ReopenDrawer-v1: grasp the open drawer's handle, push it shut, press the button,
then grasp the same handle and pull the drawer open again."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.memorybench.reopen_drawer import OPEN_Q
from tasks.memorybench.base import BUTTON_TRAVEL

APPROACH = np.array([0.0, 1.0, 0.0])  # drawers open towards -y: approach their handles along +y
CLOSING = np.array([0.0, 0.0, -1.0])  # fingers close vertically around the horizontal bar
PRE_GRASP = 0.08
PUSH_OVERSHOOT = 0.012


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    k = int(task.variation[0])
    arm = ScriptedArm(env)
    try:
        handle = task.handle_position(k)[0].cpu().numpy()
        arm.move(arm.grasp_pose(APPROACH, CLOSING, handle - PRE_GRASP * APPROACH))
        # The arm can bump the open drawer on its way (at rest it already touches an open middle or top
        # drawer): grasp the handle and push from where the drawer is now.
        handle = task.handle_position(k)[0].cpu().numpy()
        arm.move(arm.grasp_pose(APPROACH, CLOSING, handle), ignore_collision=True)
        arm.close_gripper()
        shut = handle + (float(task.drawer_qpos()[0, k]) + PUSH_OVERSHOOT) * APPROACH
        arm.move(arm.grasp_pose(APPROACH, CLOSING, shut), ignore_collision=True)
        arm.open_gripper()
        arm.move(arm.grasp_pose(APPROACH, CLOSING, shut - PRE_GRASP * APPROACH))

        arm.press(task.button_press_target()[0].cpu().numpy(), depth=BUTTON_TRAVEL * 0.6)

        arm.open_gripper()
        handle = task.handle_position(k)[0].cpu().numpy()
        # Back home, then turn the hand horizontal in front of the cabinet: one straight screw motion from above
        # the button to the shut handle would pass a wrist joint limit.
        arm.go_home()
        with arm.memory_decision():
            arm.move(arm.grasp_pose(APPROACH, CLOSING, handle - (OPEN_Q + PRE_GRASP) * APPROACH))
            arm.move(arm.grasp_pose(APPROACH, CLOSING, handle - PRE_GRASP * APPROACH))
            arm.move(arm.grasp_pose(APPROACH, CLOSING, handle), ignore_collision=True)
            arm.close_gripper()
            pulled = handle - OPEN_Q * APPROACH
            arm.move(arm.grasp_pose(APPROACH, CLOSING, pulled), ignore_collision=True)
            arm.open_gripper()
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

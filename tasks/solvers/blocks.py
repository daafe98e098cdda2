"""Scripted demonstrators for the block tasks: top-down pick and place plus the button press."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.memorybench.base import BLOCK_HALF, BUTTON_TRAVEL

HOVER = 0.12  # carry height of the TCP above the table
HOVERS = (HOVER, 0.09, 0.15)  # hover heights tried in turn before a descent
GRASP_DEPTH = 0.005  # TCP this far below the block centre


def _xy(t) -> np.ndarray:
    return t[0].cpu().numpy()[:2]


def pick_and_place(arm: ScriptedArm, block_xy: np.ndarray, goal_xy: np.ndarray, retreat: bool = True,
                   block_half: float = BLOCK_HALF, remembered_pick: bool = False,
                   remembered_place: bool = False) -> None:
    """Grasp a block (cube of half size ``block_half``) from above at ``block_xy`` and set it down at
    ``goal_xy`` (then lift off, if ``retreat``). ``remembered_pick`` / ``remembered_place``: that location is
    the one the policy must remember (the motions there are memory decisions)."""
    grasp_z = block_half - GRASP_DEPTH
    arm.open_gripper()
    with arm.memory_decision(remembered_pick):
        arm.hover_and_descend(lambda z: arm.top_down_pose(np.r_[block_xy, z]), HOVERS,
                              arm.top_down_pose(np.r_[block_xy, grasp_z]))
        arm.close_gripper()
        arm.move(arm.top_down_pose(np.r_[block_xy, HOVER]), ignore_collision=True)
    with arm.memory_decision(remembered_place):
        arm.hover_and_descend(lambda z: arm.top_down_pose(np.r_[goal_xy, z]), HOVERS,
                              arm.top_down_pose(np.r_[goal_xy, grasp_z + 0.003]), hover_ignore_collision=True)
        arm.open_gripper()
        if retreat:
            arm.move(arm.top_down_pose(np.r_[goal_xy, HOVER]))


def press_button(arm: ScriptedArm) -> None:
    arm.press(arm.base_env.button_press_target()[0].cpu().numpy(), depth=BUTTON_TRAVEL * 0.6)


def solve_put_block_back(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    try:
        start, center = _xy(task.start_patch_xy()), _xy(task.center_xy())
        half = task.block_half("block")
        pick_and_place(arm, _xy(task.block.pose.p), center, block_half=half)
        press_button(arm)
        # Grasp the block where it was put, the centre spot, not where it came to rest a few millimetres off it: the
        # offset depends on the path it came by (the variation), and the arm's motion must not show it.
        pick_and_place(arm, center, start, retreat=False, block_half=half, remembered_place=True)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)


def solve_rearrange_block(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    try:
        pick_and_place(arm, _xy(task.center_block.pose.p), _xy(task.empty_patch_xy()),
                       block_half=task.block_half("center_block"))
        press_button(arm)
        pick_and_place(arm, _xy(task.patch_block.pose.p), _xy(task.center_xy()), retreat=False,
                       block_half=task.block_half("patch_block"), remembered_pick=True)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

"""PutMoneyInSafe-v1: grasp the stack of money top-down near its end nearest the robot, turn it to point into the
safe, slide it into the named compartment (only the stack enters; the hand stays in front of the safe), let go,
back the open fingers off the stack's end, close them and push the end in."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.put_money_in_safe import DEPTH, MONEY_HALF, shelf_floor
from tasks.solvers.colosseum.common import execute_first_feasible_chain, first_feasible_chain, hold, np0, pick

GRASP_FROM_END = 0.015  # TCP from the stack's near end (the fingers are 2.2 cm wide along the stack)
MIN_GRASP_HEIGHT = 0.011  # TCP above the table: the fingertips reach 9.5 mm below it
LIFT = 0.06
CLEAR = 0.008  # stack's bottom above the compartment's floor while it slides in
HAND_OUTSIDE = 0.038  # TCP in front of the safe's front face: the hand is 3.2 cm thick along the stack
PUSH_HEIGHT = 0.0125  # TCP above the compartment's floor for the closed fingers' push
BACK_OFF = 0.025  # how far behind the stack's end the open fingers go before closing


def _lateral(axis: np.ndarray) -> np.ndarray:
    return np.array([-axis[1], axis[0], 0.0])


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    scale = task.object_scale("money")
    half_length, half_thick = MONEY_HALF[0] * scale, MONEY_HALF[2] * scale
    money = np0(task.money.pose.p)
    along = np0(task.money.pose.to_transformation_matrix()[:, :3, 0])
    along = np.r_[along[:2], 0.0] / np.linalg.norm(along[:2])
    yaw = float(task.safe_yaw()[0])
    axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])  # into the safe
    front = np0(task.safe.pose.p) - axis * DEPTH / 2
    floor = float(task.safe.pose.p[0, 2]) + shelf_floor(int(task.variation[0]))
    try:
        grasp = money - along * (half_length - GRASP_FROM_END)
        grasp[2] = max(half_thick, MIN_GRASP_HEIGHT)
        pick(arm, grasp, _lateral(along), lift=LIFT)
        closing = _lateral(axis)
        (turn,) = first_feasible_chain(arm, [[arm.top_down_pose(np0(task.agent.tcp.pose.p), closing)]])
        arm.execute(turn)
        offset = np0(task.money.pose.p) - np0(task.agent.tcp.pose.p)  # the stack's centre from the TCP
        height = floor + CLEAR + half_thick - offset[2]
        sideways = closing * (offset @ closing)  # the stack's centre beside the TCP: keep it on the centre line
        before = np.r_[(front - axis * (half_length + 0.03) - offset)[:2], height]
        inside = np.r_[(front - axis * HAND_OUTSIDE - sideways)[:2], height]
        execute_first_feasible_chain(arm, [[arm.top_down_pose(before, closing), arm.top_down_pose(inside, closing)]],
                                     ignore_collision=(False, True))  # carry, slide in
        arm.open_gripper()
        end = np0(task.money.pose.p) - axis * half_length  # the stack's near end, now resting on the floor
        push_z = floor + PUSH_HEIGHT
        behind = np.r_[(end - axis * (0.011 + BACK_OFF))[:2], push_z]
        pushed = np.r_[(front - axis * HAND_OUTSIDE)[:2], push_z]
        away = np.r_[(front - axis * (HAND_OUTSIDE + 0.08))[:2], push_z + 0.05]
        back, push, retreat = first_feasible_chain(arm, [[arm.top_down_pose(p, closing)
                                                          for p in (behind, pushed, away)]])
        arm.execute(back, ignore_collision=True)
        arm.close_gripper()
        arm.execute(push, ignore_collision=True)
        arm.execute(retreat)
        hold(arm, 10)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

"""TurnOvenOn-v1: come down on the knob with the fingers closing across its grip bar, grasp it, and turn the hand
90 degrees about the knob's (vertical) axis in two 45-degree screw motions."""
from __future__ import annotations

import numpy as np
import sapien
import torch

from sam2act_ms.geometry.rotation import yaw_quaternion

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.solvers.colosseum.common import HOVERS, first_feasible_chain, np0

CLOSING = np.array([1.0, 0.0, 0.0])  # across the grip bar (it lies along y when the knob is off)
TURN = np.deg2rad(90.0)


def _turned(pose: sapien.Pose, centre: np.ndarray, angle: float) -> sapien.Pose:
    """``pose`` turned by ``angle`` about the knob's axis (world +z, the joint's) through ``centre``."""
    turn = yaw_quaternion(torch.tensor(angle, dtype=torch.float64)).numpy()
    return sapien.Pose(centre, turn) * sapien.Pose(-centre) * pose


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    grip = np0(task.knob_grip())
    try:
        arm.open_gripper()
        arm.hover_and_descend(lambda h: arm.top_down_pose(grip + [0.0, 0.0, h], CLOSING), HOVERS,
                              arm.top_down_pose(grip, CLOSING))
        arm.close_gripper()
        grasp = sapien.Pose(np0(task.agent.tcp.pose.p), np0(task.agent.tcp.pose.q))
        axis = np.r_[grip[:2], grasp.p[2]]
        for plan in first_feasible_chain(arm, [[_turned(grasp, axis, TURN / 2), _turned(grasp, axis, TURN)]]):
            arm.execute(plan, ignore_collision=True)
        arm.open_gripper()
        try:
            arm.move(sapien.Pose(np0(task.agent.tcp.pose.p) + [0.0, 0.0, 0.08], np0(task.agent.tcp.pose.q)))
        except PlanningFailed:  # a wrist near its limit after the turn: leave in joint space instead
            arm.go_home()
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

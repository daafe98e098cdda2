"""GetIceFromFridge-v1: grasp the cup from the side (the hand approaching along the fridge's inward normal, fingers
closing horizontally), lift it until its rim is level with the lever's upper half, carry it in front of the
dispenser and push it straight in until its far side is 2 cm past the lever's resting plane; the demo ends with
the cup held against the pushed lever."""
from __future__ import annotations

import numpy as np

from tasks.colosseum.get_ice_from_fridge import CUP_HEIGHT, CUP_RADIUS, HOOD_BOTTOM, LEVER_HALF_THICK, LEVER_LENGTH
from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.solvers.colosseum.common import first_feasible_chain, hold, np0

PRE_GRASP = 0.10  # TCP behind the cup (away from the fridge) before the straight approach
MIN_GRASP_HEIGHT = 0.035  # keeps the hand off the table on a small cup
RIM_ON_LEVER = 0.6  # the cup's rim this far up the lever, from its lower edge
PUSH = 0.02  # the cup's far side past the lever's resting plane
STANDOFF = 0.06  # the cup's far side in front of the lever before the push
SETTLE_STEPS = 10


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    yaw = float(task.fridge_frame()[1][0])
    inward = np.array([-np.cos(yaw), -np.sin(yaw), 0.0])  # towards the door
    closing = np.array([-inward[1], inward[0], 0.0])
    s_cup, s_fridge = task.object_scale("cup"), task.object_scale("fridge")
    radius, height = CUP_RADIUS * s_cup, CUP_HEIGHT * s_cup
    cup = np0(task.cup.pose.p)
    grasp = np.r_[cup[:2], max(cup[2], MIN_GRASP_HEIGHT)]  # TCP at the cup's axis
    hinge = np0(task.lever_hinge())
    tip = hinge[2] - LEVER_LENGTH * s_fridge
    rim = tip + RIM_ON_LEVER * (HOOD_BOTTOM * s_fridge - tip)
    lift = grasp[2] - cup[2] + (rim - height / 2)  # TCP height that puts the cup's rim at ``rim``
    lever_face = hinge[:2] - inward[:2] * LEVER_HALF_THICK * s_fridge
    # TCP positions: the cup's axis is (grasp - cup) off the TCP's only in height, so along the approach the
    # cup's far side is ``radius`` ahead of the TCP.
    front = np.r_[lever_face - inward[:2] * (radius + STANDOFF), lift]
    pushed = np.r_[lever_face - inward[:2] * (radius - PUSH), lift]
    pose = lambda p: arm.grasp_pose(inward, closing, p)  # noqa: E731
    try:
        arm.open_gripper()
        reach, approach = first_feasible_chain(arm, [[pose(grasp - PRE_GRASP * inward), pose(grasp)]])
        arm.execute(reach)
        arm.execute(approach, ignore_collision=True)
        arm.close_gripper()
        up, carry, push = first_feasible_chain(arm, [[pose(np.r_[grasp[:2], lift]), pose(front), pose(pushed)]])
        arm.execute(up, ignore_collision=True)
        arm.execute(carry)
        arm.execute(push, ignore_collision=True)
        hold(arm, SETTLE_STEPS)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

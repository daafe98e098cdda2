"""EmptyDishwasher-v1: hook the closed gripper (pointing down) behind the door's lip and sweep it along the lip's
arc down to 50 degrees (gravity lays the door the rest of the way); grasp the rack's handle tab top-down (fingers
closing across it) and pull the rack out; grasp the plate's top rim top-down across its thickness, lift it
out, carry it beside the dishwasher and set it down on the table (it topples onto its face)."""
from __future__ import annotations

import numpy as np

from tasks.colosseum.empty_dishwasher import (DOOR_GAP, DOOR_HEIGHT, FLOOR_TOP, HALF_WIDTH, PLATE_RADIUS, RACK_BOTTOM,
                                              RACK_FRONT, RACK_LIFT, RACK_TRAVEL, RACK_WALL_HEIGHT, TAB_HALF)
from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.solvers.colosseum.common import first_feasible_chain, hold, np0

LIP_HOOK = 0.015  # TCP below the lip's top edge
FINGER_OFF_DOOR = 0.016  # TCP off the door's inner face
SWEEP_END, SWEEP_STEP = np.deg2rad(50.0), np.deg2rad(12.5)
TAB_GRASP_BELOW_TOP = 0.015
RACK_PULL_SHORT = 0.02  # stop this short of the rack's limit
PLATE_GRASP_DEPTH = 0.02  # TCP below the plate's top
PLATE_CLEAR = 0.03  # plate bottom over the rack's walls while carried
DROP_AT = (0.10, -(HALF_WIDTH + 0.13))  # dishwasher frame (x unscaled from the front, y past its side, m)
RELEASE_ABOVE = 0.01


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    s, sp = task.object_scale("dishwasher"), task.object_scale("plate")
    origin, yaw = (np0(t) if t.ndim > 1 else float(t[0]) for t in task.frame())
    c, si = np.cos(yaw), np.sin(yaw)

    def world(local) -> np.ndarray:
        x, y, z = local
        return origin + np.array([c * x - si * y, si * x + c * y, z])

    out = np.array([c, si, 0.0])  # the dishwasher's +x: out of its front
    across = np.array([-si, c, 0.0])  # its +y
    try:
        # The door: the TCP behind the lip at angle phi, and along its arc down.
        arm.close_gripper()
        hinge = np.array([0.0, 0.0, FLOOR_TOP * s])
        r, off = DOOR_HEIGHT * s - LIP_HOOK, FINGER_OFF_DOOR - DOOR_GAP * s
        arc = lambda phi: world(hinge + r * np.array([np.sin(phi), 0.0, np.cos(phi)])  # noqa: E731
                                + off * np.array([-np.cos(phi), 0.0, np.sin(phi)]))
        angles = np.r_[np.arange(0.0, SWEEP_END, SWEEP_STEP), SWEEP_END]
        lip_top = (FLOOR_TOP + DOOR_HEIGHT) * s
        over = [world(np.array([0.05, 0.0, lip_top + 0.04])), np.r_[arc(0.0)[:2], lip_top + 0.05]]  # not through it
        points = over + [arc(a) for a in angles]
        points.append(points[-1] + [0.0, 0.0, 0.06])
        plans = first_feasible_chain(arm, [[arm.top_down_pose(p, closing) for p in points]
                                           for closing in (across, out)])
        for k, plan in enumerate(plans):
            arm.execute(plan, ignore_collision=1 < k < len(plans) - 1)
        hold(arm, 15)
        # The rack: grasp its tab from the front and pull.
        tab = world(np.array([RACK_FRONT * s + TAB_HALF[0] * s, 0.0,
                              (FLOOR_TOP + RACK_LIFT + RACK_BOTTOM + 2 * TAB_HALF[2]) * s - TAB_GRASP_BELOW_TOP]))
        pull = RACK_TRAVEL * s - RACK_PULL_SHORT
        arm.open_gripper()
        arm.hover_and_descend(lambda h: arm.top_down_pose(tab + [0.0, 0.0, h], across), (0.08, 0.06, 0.11),
                              arm.top_down_pose(tab, across))
        arm.close_gripper()
        arm.execute(arm.plan(arm.top_down_pose(tab + pull * out, across)), ignore_collision=True)
        arm.open_gripper()
        arm.move(arm.top_down_pose(tab + pull * out + [0.0, 0.0, 0.08], across))
        # The plate: top-down across its thickness, lift, carry beside the dishwasher, set down.
        plate = np0(task.plate.pose.p)
        top = plate + [0.0, 0.0, PLATE_RADIUS * sp - PLATE_GRASP_DEPTH]
        bottom_below_tcp = top[2] - (plate[2] - PLATE_RADIUS * sp)
        walls = (FLOOR_TOP + RACK_LIFT + RACK_BOTTOM + RACK_WALL_HEIGHT) * s
        carry_z = walls + PLATE_CLEAR + bottom_below_tcp
        arm.hover_and_descend(lambda h: arm.top_down_pose(top + [0.0, 0.0, h], across), (0.08, 0.06, 0.11),
                              arm.top_down_pose(top, across))
        arm.close_gripper()
        drop = world(np.array([DROP_AT[0] * s, DROP_AT[1] * s, 0.0]))
        bottom_below_tcp = float(task.agent.tcp.pose.p[0, 2]) - (float(task.plate.pose.p[0, 2]) - PLATE_RADIUS * sp)
        points = [np.r_[top[:2], carry_z], np.r_[drop[:2], carry_z], np.r_[drop[:2], bottom_below_tcp + RELEASE_ABOVE]]
        lift, carry, lower = first_feasible_chain(arm, [[arm.top_down_pose(p, across) for p in points]])
        arm.execute(lift, ignore_collision=True)
        arm.execute(carry)
        arm.execute(lower, ignore_collision=True)
        arm.open_gripper()
        arm.move(arm.top_down_pose(points[1], across))
        hold(arm, 15)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

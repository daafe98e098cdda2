"""CloseBox-v1 and CloseLaptopLid-v1: reach behind the lid, open past vertical, and sweep it shut along its arc.

The closed gripper (pointing down) touches the lid's outer face near its free edge, then follows the arc the
face's point describes as the hinge angle falls, in straight segments of about 15 degrees, to 20 degrees above
shut; the lid falls the rest of the way.
"""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.solvers.colosseum.common import first_feasible_chain, hold, np0

RADIUS = 0.8  # contact point along the lid, as a fraction of its length from the hinge
STANDOFF = 0.02  # TCP distance off the lid's outer face
END_ANGLE = np.deg2rad(20.0)
STEP = np.deg2rad(15.0)
CLEARANCE = 0.08  # TCP height over the lid's free edge when reaching behind it


def _contact(hinge: np.ndarray, yaw: float, length: float, angle: float, standoff: float) -> np.ndarray:
    """World point ``standoff`` off the lid's outer face at RADIUS of its length, for hinge angle ``angle``."""
    along = np.array([-np.cos(angle), 0.0, np.sin(angle)])  # the lid, from the hinge (body frame)
    normal = np.array([np.sin(angle), 0.0, np.cos(angle)])  # its outer face (the top when shut)
    local = RADIUS * length * along + standoff * normal
    c, s = np.cos(yaw), np.sin(yaw)
    return hinge + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1], local[2]])


def _sweep(arm: ScriptedArm, hinge: np.ndarray, yaw: float, length: float, start: float,
           closing: np.ndarray) -> list:
    """The poses of the whole motion, with the fingers closing along ``closing``: over the lid's free edge (high
    enough to clear it), down behind it, along the arc, and up."""
    tip = _contact(hinge, yaw, length / RADIUS, start, 0.0)
    behind = _contact(hinge, yaw, length, start, STANDOFF + 0.04)
    toward_robot = np.array([-np.cos(yaw), -np.sin(yaw), 0.0])
    over = np.r_[behind[:2], tip[2] + CLEARANCE]
    points = [over + 0.10 * toward_robot, over, behind]
    points += [_contact(hinge, yaw, length, a, STANDOFF) for a in np.r_[np.arange(start, END_ANGLE, -STEP), END_ANGLE]]
    points.append(points[-1] + [0.0, 0.0, 0.08])
    return [arm.top_down_pose(p, closing) for p in points]


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    hinge, yaw, length = task.hinge_frame()
    hinge, yaw = np0(hinge), float(yaw[0])
    start = float(task.lid_angle()[0])
    try:
        arm.close_gripper()
        # The closed gripper pushes with any horizontal closing axis: take the first (along the hinge, then
        # turned by 45 and 90 degrees) whose whole motion plans.
        closings = [np.array([-np.sin(yaw + a), np.cos(yaw + a), 0.0]) for a in (0.0, np.pi / 4, -np.pi / 4, np.pi / 2)]
        plans = first_feasible_chain(arm, [_sweep(arm, hinge, yaw, length, start, c) for c in closings])
        for k, plan in enumerate(plans):
            arm.execute(plan, ignore_collision=3 <= k < len(plans) - 1)
        hold(arm, 10)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

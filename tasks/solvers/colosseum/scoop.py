"""ScoopWithSpatula-v1: grasp the spatula's handle top-down over its front foot, tilt it 10 degrees blade down (the
feet clear the table, the blade's top sinks below its surface), slide it along its axis until the blade is under the
cube, and lift it level: the blade comes up under the cube and carries it."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.scoop_with_spatula import HANDLE
from tasks.solvers.colosseum.common import execute_first_feasible_chain, hold, np0, pick

TILT = np.deg2rad(10.0)
RAISE = 0.002  # TCP above its grasp height while the tilted blade slides (the front foot clears the table)
LIFT = 0.10


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    yaw = float(task.spatula_yaw()[0])
    along = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    lateral = np.array([-along[1], along[0], 0.0])
    grasp = np0(task.spatula.pose.p) + [0.0, 0.0, HANDLE[0][2] * task.object_scale("spatula")]
    reach = float((np0(task.cube.pose.p) - np0(task.blade_center())) @ along)  # blade centre to under the cube
    tilted = -np.cos(TILT) * np.array([0.0, 0.0, 1.0]) - np.sin(TILT) * along  # the approach, tilted blade down
    try:
        pick(arm, grasp, lateral, lift=0.03)
        start = grasp + [0.0, 0.0, RAISE]
        under = start + along * reach
        poses = [arm.grasp_pose(tilted, lateral, start), arm.grasp_pose(tilted, lateral, under),
                 arm.top_down_pose(under + [0.0, 0.0, LIFT], lateral)]
        execute_first_feasible_chain(arm, [poses], ignore_collision=(True, True, False))  # lower, slide, lift
        hold(arm, 10)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

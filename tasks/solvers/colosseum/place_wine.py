"""PlaceWineAtRackLocation-v1: grasp the standing bottle's neck top-down (the palm would hit the neck above a
grasp on the body), lift it over the rack's walls, bring it (measured in the hand) over the named compartment and lower it in."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.place_wine_at_rack_location import BASE, BODY_HALF, NECK_HALF, WALL_HEIGHT
from tasks.solvers.colosseum.common import execute_first_feasible_chain, np0, pick, release_and_back_off

CLOSING = np.array([1.0, 0.0, 0.0])  # the hand, wide along its closing axis, stays clear of the rack beside it
GRASP_BELOW_TOP = 0.025  # TCP below the neck's top
CLEAR = 0.04  # bottle bottom above the rack's walls while carried
RELEASE_ABOVE = 0.01  # bottle bottom above the compartment's floor at release


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    half = BODY_HALF * task.object_scale("bottle")
    bottle, cell = np0(task.bottle.pose.p), np0(task.cell_center())
    top = half + 2 * NECK_HALF * task.object_scale("bottle")  # above the bottle's centre
    grasp = bottle + [0.0, 0.0, top - GRASP_BELOW_TOP]
    rack_scale = task.object_scale("rack")
    walls_top = (BASE + WALL_HEIGHT) * rack_scale
    try:
        pick(arm, grasp, CLOSING, lift=walls_top + CLEAR - (bottle[2] - half))
        offset = np0(task.bottle.pose.p) - np0(task.agent.tcp.pose.p)  # bottle centre from the TCP
        above = np.r_[cell[:2] - offset[:2], walls_top + CLEAR + half - offset[2]]
        down = np.r_[above[:2], cell[2] + RELEASE_ABOVE + half - offset[2]]
        execute_first_feasible_chain(arm, [[arm.top_down_pose(above, CLOSING), arm.top_down_pose(down, CLOSING)]],
                                     ignore_collision=(True, True))
        release_and_back_off(arm, down + [0.0, 0.0, 0.08], CLOSING, settle_steps=5)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

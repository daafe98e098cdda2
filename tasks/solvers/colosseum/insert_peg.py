"""InsertOntoSquarePeg-v1: grasp the ring's nearest bar top-down, lift it above the spokes, bring the ring's
centre (measured in the hand) over the named spoke and lower it down the spoke."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.insert_onto_square_peg import PLATE_HALF, RING_INNER, RING_OUTER
from tasks.solvers.colosseum.common import lower_and_release, np0, pick

CARRY_ABOVE = 0.05  # ring height above the spoke's top while it is carried over
DROP_ABOVE_PLATE = 0.035  # ring centre height above the plate at release
GRASP_BELOW_TOP = 0.008  # TCP below the ring's top face at the grasp
MIN_GRASP_HEIGHT = 0.012  # the finger tips reach below the TCP: keep them off the table


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    ring = task.ring
    centre = np0(ring.pose.p)
    rotation = ring.pose.to_transformation_matrix()[0, :3, :3].cpu().numpy()
    scale = task.object_scale("ring")
    # Of the ring's four bars, grasp the one nearest the robot (-x), fingers closing across it.
    axes = [rotation[:, 0], rotation[:, 1], -rotation[:, 0], -rotation[:, 1]]
    out = min(axes, key=lambda a: a[0])
    bar = centre + out * (RING_OUTER + RING_INNER) / 2 * scale
    bar[2] = max(2 * bar[2] - GRASP_BELOW_TOP, MIN_GRASP_HEIGHT)
    top = np0(task.spoke_top())
    try:
        pick(arm, bar, out, lift=top[2] + CARRY_ABOVE - bar[2])
        offset = np0(ring.pose.p) - np0(task.agent.tcp.pose.p)  # the ring's centre, from the TCP
        above = np.r_[top[:2] - offset[:2], top[2] + CARRY_ABOVE - offset[2]]
        down = above.copy()
        down[2] = 2 * PLATE_HALF[2] * task.object_scale("plate") + DROP_ABOVE_PLATE - offset[2]
        lower_and_release(arm, above, down, out, carry_ignores_collision=False)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

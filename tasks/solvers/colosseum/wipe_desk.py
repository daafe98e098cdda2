"""WipeDesk-v1: grasp the sponge top-down across its width, turn it so that its length lies across the dirt patch's
long axis, press it onto the table at one end of the patch and wipe back and forth along that axis in overlapping
passes (shifting sideways between them while still on the table) until the spots' extent is covered; then lift
it. Spots a pass missed (the sponge slips in the hand) are wiped by one more round over what is left."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.wipe_desk import SPONGE_HALF
from tasks.solvers.colosseum.common import first_feasible_chain, hold, np0, pick

GRASP_BELOW_TOP = 0.01  # TCP below the sponge's top face
CARRY = 0.05  # sponge bottom above the table while carried
PRESS = 0.002  # sponge bottom below the table top while wiping (the table pushes back)
OVERLAP = 0.8  # pass spacing, as a fraction of the sponge's length
ROUNDS = 2
HOVERS = (0.06, 0.09, 0.12)  # TCP above the grasp point before the descent, tried in turn


def _wipe_poses(arm: ScriptedArm, task, spots: np.ndarray, below: float) -> list:
    """TCP poses of one round over ``spots`` (world, (n, 3)): down at the start of the first pass, the passes,
    and up. ``below``: the sponge's bottom under the TCP."""
    x0, y0, yaw = np0(task.patch())
    along = np.array([-np.sin(yaw), np.cos(yaw), 0.0])  # the patch's long axis: the wiping direction
    across = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    rel = spots[:, :2] - [x0, y0]
    u, v = rel @ across[:2], rel @ along[:2]  # spot coordinates across and along the patch
    s = task.object_scale("sponge")
    length, width = 2 * SPONGE_HALF[0] * s, 2 * SPONGE_HALF[1] * s
    lo, hi = u.min() + 0.3 * length, u.max() - 0.3 * length  # pass centres: each pass reaches 0.2 length past
    passes = max(1, int(np.ceil((hi - lo) / (OVERLAP * length))) + 1) if hi > lo else 1
    offsets = np.linspace(lo, hi, passes) if hi > lo else np.array([(u.min() + u.max()) / 2])
    ends = (v.min() - 0.2 * width, v.max() + 0.2 * width)
    centre = np.array([x0, y0, 0.0])
    z = -PRESS + below
    points = []
    for k, offset in enumerate(offsets):
        a, b = ends if k % 2 == 0 else ends[::-1]
        points += [centre + offset * across + a * along, centre + offset * across + b * along]
    points = [p + [0.0, 0.0, z] for p in points]
    up = [p + [0.0, 0.0, CARRY] for p in (points[0], points[-1])]
    return [arm.top_down_pose(p, along) for p in (up[0], *points, up[1])]


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    sponge = np0(task.sponge.pose.p)
    s = task.object_scale("sponge")
    top = sponge[2] + SPONGE_HALF[2] * s
    short = task.sponge.pose.to_transformation_matrix()[0, :3, 1].cpu().numpy()  # the sponge's width axis
    try:
        pick(arm, np.r_[sponge[:2], top - GRASP_BELOW_TOP], short, hovers=HOVERS, lift=CARRY + GRASP_BELOW_TOP)
        for _ in range(ROUNDS):
            left = np0(task.dirt_left())
            if not left.any():
                break
            below = float(task.agent.tcp.pose.p[0, 2] - task.sponge.pose.p[0, 2]) + SPONGE_HALF[2] * s
            plans = first_feasible_chain(arm, [_wipe_poses(arm, task, np0(task.dirt_xyz())[left], below)])
            for k, plan in enumerate(plans):
                arm.execute(plan, ignore_collision=0 < k < len(plans) - 1)
        hold(arm, 3)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

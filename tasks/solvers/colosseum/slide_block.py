"""SlideBlockToColorTarget-v1: with the gripper closed, come down behind the block (opposite the target) and push
it in a straight line until its centre is over the target's."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.solvers.colosseum.common import first_feasible_chain, hold, horizontal, np0

BEHIND = 0.035  # TCP start behind the block's face
PUSH_HEIGHT = 0.02  # TCP height above the table while pushing
FINGER_HALF = 0.01  # the closed fingers' half thickness along the push


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    block, target = np0(task.block.pose.p), np0(task.target_center())
    half = float(task.block.pose.p[0, 2])  # the block rests on the table: its centre height is its half size
    push = horizontal(target - block)
    side = np.array([-push[1], push[0], 0.0])
    start = block - (half + BEHIND) * push
    end = target - (half + FINGER_HALF) * push
    start[2] = end[2] = PUSH_HEIGHT
    try:
        arm.close_gripper()
        # The closed fingers push with their flat side (closing across the push) or their edge.
        plans = first_feasible_chain(arm, [
            [arm.top_down_pose(p, closing) for p in (start + [0.0, 0.0, 0.1], start, end, end + [0.0, 0.0, 0.1])]
            for closing in (side, push)
        ])
        for k, plan in enumerate(plans):
            arm.execute(plan, ignore_collision=k == 2)
        hold(arm, 5)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

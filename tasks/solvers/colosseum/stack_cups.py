"""StackCups-v1: one after the other, grasp each other cup by the rim nearest the robot (fingers straddling the
wall), carry it over the cup stack (its axis, measured in the hand, over the named cup's), lower it until it is
2 cm above its nesting height and let the taper seat it."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.stack_cups import HEIGHT, NEST_STEP, R1, WALL
from tasks.solvers.colosseum.common import lower_and_release, np0, pick

CLOSING = np.array([1.0, 0.0, 0.0])  # radial at the rim wall facing the robot; the hand spans along x, not the row
GRASP_BELOW_RIM = 0.008
DROP = 0.02  # released this far above its seat
CLEAR = 0.03  # carried cup's bottom above the stack's rim


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    target = task.target_cup()
    others = [c for c in task.cups if c is not target]
    try:
        for level, cup in enumerate(others, start=1):
            base, under = np0(cup.pose.p), np0(target.pose.p)
            scale = task.object_scale(cup.name)
            rim = base + [-(R1 - WALL) * scale, 0.0, HEIGHT * scale - GRASP_BELOW_RIM]
            top_of_stack = under[2] + HEIGHT + (level - 1) * NEST_STEP
            pick(arm, rim, CLOSING, lift=top_of_stack + CLEAR - base[2])  # its bottom CLEAR over the stack
            offset = np0(cup.pose.p) - np0(task.agent.tcp.pose.p)  # the cup's base centre from the TCP
            above = np.r_[under[:2] - offset[:2], top_of_stack + CLEAR - offset[2]]
            down = np.r_[above[:2], under[2] + level * NEST_STEP + DROP - offset[2]]
            lower_and_release(arm, above, down, CLOSING, carry_ignores_collision=True)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

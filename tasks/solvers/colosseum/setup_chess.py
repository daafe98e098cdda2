"""SetupChess-v1: one displaced piece after the other, pick it top-down near its top (the fingers closing along the
board's files, where its neighbours are never nearer than two squares), lift it over the other pieces, carry it (its
base measured in the hand) over its starting square and set it down there."""
from __future__ import annotations

import numpy as np

from tasks.colosseum.setup_chess import BOARD_THICK, HEIGHTS
from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.solvers.colosseum.common import hold, np0, pick, place_down

GRASP_BELOW_TOP = 0.015
CLEAR = 0.09  # the carried piece's bottom over the board (the tallest piece is 7 cm)
RELEASE_ABOVE = -0.002  # pressed onto the board, so that its friction holds the piece as the fingers open


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    yaw = float(task.board_frame()[1][0])
    closing = np.array([np.cos(yaw), np.sin(yaw), 0.0])  # along the files
    homes = np0(task.home_squares())
    try:
        for k in task.displaced_pieces():
            piece = task.pieces[k]
            height = HEIGHTS[task.kinds[k]] * task.object_scale(piece.name)
            base = np0(piece.pose.p)
            grasp = base + [0.0, 0.0, height - GRASP_BELOW_TOP]
            pick(arm, grasp, closing, lift=CLEAR + BOARD_THICK - base[2])
            hold(arm, 3)
            offset = np0(piece.pose.p) - np0(task.agent.tcp.pose.p)  # its bottom's centre from the TCP, as it hangs
            place_down(arm, np.r_[homes[k, :2] - offset[:2], homes[k, 2] - offset[2] + RELEASE_ABOVE], closing,
                       retreat=0.08)
        hold(arm, 10)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

"""StraightenRope-v1: grasp the head segment top-down across the rope, lift it 3 cm, carry it in a straight line
down onto the head's target (the rope dragging behind) and let go; then grasp the tail segment the same way and
pull it onto the tail's target, 1 cm short of the straight rope's span so the head stays where it was put. Where
the reach to an end plans very long from where the arm is (near a singularity), the arm goes home first."""
from __future__ import annotations

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm, final_success, reset_for_demo
from tasks.colosseum.straighten_rope import SEGMENTS
from tasks.solvers.colosseum.common import hold, horizontal, np0, pick

MIN_GRASP_HEIGHT = 0.014  # TCP above the table: the fingertips clear it
LIFT = 0.03  # the end carried this high above its grasp height
SLACK = 0.01  # the tail put this much short of its target's centre
HOVERS = (0.06, 0.09, 0.12, 0.16)
RETREAT = 0.04  # the TCP's lift off the released end
LONG_PLAN = 150  # waypoints: a reach this long passes near a singularity (seen: 565, against 40-60 from rest)


def _reach_length(arm: ScriptedArm, grasp: np.ndarray, closing: np.ndarray, hover: float) -> float:
    """Waypoints of the plan to ``hover`` above ``grasp`` from where the arm is (inf: none)."""
    try:
        return len(arm.plan(arm.top_down_pose(grasp + [0.0, 0.0, hover], closing))["position"])
    except PlanningFailed:
        return float("inf")


def _by_plan_length(arm: ScriptedArm, grasp: np.ndarray, closing: np.ndarray) -> tuple[float, ...]:
    """HOVERS, the one reached by the shortest plan first (a reach can pass near a singularity at one height and
    not at another)."""
    return tuple(sorted(HOVERS, key=lambda h: _reach_length(arm, grasp, closing, h)))


def _move_end(arm: ScriptedArm, link, goal: np.ndarray) -> None:
    """Grasp the end segment ``link`` at its centre across the rope, carry it to ``goal`` (its centre's xy) and
    release it on the table."""
    pose = link.pose
    centre = np0(pose.p)
    axis = horizontal(pose.to_transformation_matrix()[0, :3, 0].cpu().numpy())
    closing = np.array([-axis[1], axis[0], 0.0])
    grasp = np.r_[centre[:2], max(float(centre[2]), MIN_GRASP_HEIGHT)]
    hovers = _by_plan_length(arm, grasp, closing)
    if _reach_length(arm, grasp, closing, hovers[0]) > LONG_PLAN:
        arm.go_home()  # the arm is in a poor configuration for this reach: start it from the rest one
        hovers = _by_plan_length(arm, grasp, closing)
    pick(arm, grasp, closing, hovers=hovers, lift=LIFT)
    offset = np0(link.pose.p)[:2] - np0(arm.base_env.agent.tcp.pose.p)[:2]  # where the segment hangs from the TCP
    down = np.r_[goal[:2] - offset, grasp[2] + 0.003]
    arm.move(arm.top_down_pose(down, closing), ignore_collision=True)  # the rope drags on the table behind the end
    arm.open_gripper()
    arm.move(arm.top_down_pose(down + [0.0, 0.0, RETREAT], closing))


def solve(env, seed: int, variation: int | None = None) -> bool:
    reset_for_demo(env, seed, variation)
    task = env.unwrapped
    arm = ScriptedArm(env)
    head_target, tail_target = np0(task.head_target.pose.p), np0(task.tail_target.pose.p)
    towards_head = horizontal(head_target - tail_target)
    try:
        _move_end(arm, task.rope.links_map["rope_0"], head_target)
        _move_end(arm, task.rope.links_map[f"rope_{SEGMENTS - 1}"], tail_target + SLACK * towards_head)
        hold(arm, 5)
    except PlanningFailed as e:
        return arm.failed(e)
    return final_success(env)

"""Planner moves the Colosseum demonstrators share: top-down pick and place, straight pushes, arcs."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm

HOVERS = (0.12, 0.09, 0.16)  # heights above a grasp or place point tried in turn for the straight descent


def np0(t) -> np.ndarray:
    """The first env's row of a batched tensor, as numpy."""
    return t[0].cpu().numpy()


def horizontal(v: Sequence[float]) -> np.ndarray:
    """The unit vector of ``v`` projected on the table plane."""
    v = np.array([v[0], v[1], 0.0], dtype=float)
    return v / np.linalg.norm(v)


def pick(arm: ScriptedArm, point: np.ndarray, closing: Sequence[float], hovers: Sequence[float] = HOVERS,
         lift: float = 0.12) -> None:
    """Open, descend top-down onto ``point`` (the TCP's grasp point) with the fingers closing along ``closing``,
    grasp, and lift straight up by ``lift`` (or, where that straight motion cannot be planned, by 70 % or 50 % of
    it)."""
    arm.open_gripper()
    arm.hover_and_descend(lambda h: arm.top_down_pose(point + [0.0, 0.0, h], closing), hovers,
                          arm.top_down_pose(point, closing))
    arm.close_gripper()
    (plan,) = first_feasible_chain(arm, [[arm.top_down_pose(point + [0.0, 0.0, f * lift], closing)]
                                         for f in (1.0, 0.7, 0.5)])
    arm.execute(plan, ignore_collision=True)


def place_down(arm: ScriptedArm, point: np.ndarray, closing: Sequence[float], hovers: Sequence[float] = HOVERS,
               retreat: float | None = 0.10) -> None:
    """Carry the grasped object over ``point`` (where the TCP must be at release), descend, release, and lift
    off by ``retreat`` (None: stay)."""
    arm.hover_and_descend(lambda h: arm.top_down_pose(point + [0.0, 0.0, h], closing), hovers,
                          arm.top_down_pose(point, closing), hover_ignore_collision=True)
    arm.open_gripper()
    if retreat is not None:
        arm.move(arm.top_down_pose(point + [0.0, 0.0, retreat], closing))


def hold(arm: ScriptedArm, steps: int) -> None:
    """Keep the arm and gripper where they are for ``steps`` control steps (lets objects settle)."""
    qpos = arm.solver.robot.get_qpos()[0, :7].cpu().numpy()
    for _ in range(steps):
        arm.env.step(np.hstack([qpos, arm.solver.gripper_state]))


def plan_chain(arm: ScriptedArm, poses: Sequence) -> list[dict]:
    """Screw plans through ``poses`` in turn, each from where the previous one ends (all on paper: nothing
    moves); raises PlanningFailed if any of them cannot be planned."""
    start = arm.solver.robot.get_qpos()[0].cpu().numpy()
    plans = []
    for pose in poses:
        plan = arm.plan(pose, start)
        if len(plan["position"]):
            start = np.r_[plan["position"][-1], start[7:]]
        plans.append(plan)
    return plans


def first_feasible_chain(arm: ScriptedArm, candidates: Sequence[Sequence]) -> list[dict]:
    """The plans of the first chain of poses in ``candidates`` that plans all the way (see :func:`plan_chain`)."""
    failure: PlanningFailed | None = None
    for poses in candidates:
        try:
            return plan_chain(arm, poses)
        except PlanningFailed as e:
            failure = e
    raise PlanningFailed(f"none of {len(candidates)} candidate motion chains plans: {failure}")



def pick_stick(arm: ScriptedArm, stick: np.ndarray, stick_half_z: float, closing: Sequence[float],
               min_grasp_height: float, carry: float) -> float:
    """Grasp a stick lying on the table at its middle, top-down, and lift it to ``carry`` -> how far the stick's
    bottom hangs below the TCP (m), to lower it to a height above the table."""
    grasp = np.r_[stick[:2], max(stick[2], min_grasp_height)]
    pick(arm, grasp, closing, lift=carry - grasp[2])
    task = arm.base_env
    return float(task.agent.tcp.pose.p[0, 2] - task.stick.pose.p[0, 2]) + stick_half_z


def sweep_stick(arm: ScriptedArm, start: np.ndarray, end: np.ndarray, direction: np.ndarray, carry: float,
                settle_steps: int) -> None:
    """Lower the held stick at ``start`` (TCP position), sweep it straight to ``end`` and lift it 8 cm, holding it
    across the sweep (the stick lies across the closing axis, so the fingers close along ``direction``; the
    opposite closing is tried when that does not plan); then let the scene settle for ``settle_steps``."""
    chains = [[arm.top_down_pose(p, closing) for p in (start + [0.0, 0.0, carry], start, end, end + [0.0, 0.0, 0.08])]
              for closing in (direction, -direction)]
    for k, plan in enumerate(first_feasible_chain(arm, chains)):
        arm.execute(plan, ignore_collision=k in (1, 2))  # the lowering and the sweep touch the table and the object
    hold(arm, settle_steps)


def lower_and_release(arm: ScriptedArm, above: np.ndarray, down: np.ndarray, closing: Sequence[float],
                      carry_ignores_collision: bool) -> None:
    """Carry the held object to the TCP position ``above``, lower it to ``down`` (contact allowed), open the
    gripper, back up to ``above`` and let the scene settle (both motions are planned before either runs)."""
    carry, lower = first_feasible_chain(arm, [[arm.top_down_pose(above, closing), arm.top_down_pose(down, closing)]])
    arm.execute(carry, ignore_collision=carry_ignores_collision)
    arm.execute(lower, ignore_collision=True)
    arm.open_gripper()
    arm.move(arm.top_down_pose(above, closing))
    hold(arm, 5)

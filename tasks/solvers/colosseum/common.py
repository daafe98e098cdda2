"""Planner moves the Colosseum demonstrators share: top-down pick and place, straight pushes, arcs."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from tasks.planner import PlanningFailed, ScriptedArm

HOVERS = (0.12, 0.09, 0.16)  # heights above a grasp or place point tried in turn for the straight descent
# push_with_stick (Hockey, ReachAndDrag: a 2.4 cm thick stick lying along y):
STICK_CLOSING = np.array([1.0, 0.0, 0.0])  # across the stick
STICK_MIN_GRASP_HEIGHT = 0.014
STICK_GAP = 0.03  # between the lowered stick and the pushed object's near face
STICK_SWEEP_HEIGHT = 0.004  # stick bottom above the table during the sweep
STICK_CARRY = 0.12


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


def execute_first_feasible_chain(arm: ScriptedArm, candidates: Sequence[Sequence],
                                 ignore_collision: Sequence[bool]) -> None:
    """Plan the first chain of poses in ``candidates`` that plans all the way (:func:`first_feasible_chain`: every
    motion is planned before any runs), then run its motions in turn, motion ``k`` ignoring collisions where
    ``ignore_collision[k]`` (one flag per pose of a chain)."""
    plans = first_feasible_chain(arm, candidates)
    for plan, ignore in zip(plans, ignore_collision, strict=True):
        arm.execute(plan, ignore_collision=ignore)


def release_and_back_off(arm: ScriptedArm, back_off_to: np.ndarray, closing: Sequence[float],
                         settle_steps: int) -> None:
    """Open the gripper, move the TCP top-down (fingers closing along ``closing``) to ``back_off_to`` and let the
    scene settle for ``settle_steps`` control steps."""
    arm.open_gripper()
    arm.move(arm.top_down_pose(back_off_to, closing))
    hold(arm, settle_steps)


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
    # The lowering and the sweep touch the table and the object.
    execute_first_feasible_chain(arm, chains, ignore_collision=(False, True, True, False))
    hold(arm, settle_steps)


def push_with_stick(arm: ScriptedArm, stick_half: Sequence[float], pushed: np.ndarray, pushed_half: float,
                    goal: np.ndarray, settle_steps: int, gap: float = STICK_GAP,
                    sweep_height: float = STICK_SWEEP_HEIGHT, closing: Sequence[float] = STICK_CLOSING,
                    min_grasp_height: float = STICK_MIN_GRASP_HEIGHT, carry: float = STICK_CARRY) -> None:
    """Push an object with the task's stick (``task.stick``, unscaled half extents ``stick_half``, lying along y):
    grasp the stick (:func:`pick_stick`), lower it across the line from the object's centre ``pushed`` to ``goal``,
    ``gap`` short of the object's near face (``pushed_half`` from its centre) with the stick's bottom
    ``sweep_height`` above the table, and sweep until the object's centre reaches ``goal`` (:func:`sweep_stick`)."""
    task = arm.base_env
    stick_half_x = stick_half[0] * task.object_scale("stick")
    direction = horizontal(goal - pushed)
    below = pick_stick(arm, np0(task.stick.pose.p), stick_half[2] * task.object_scale("stick"), closing,
                       min_grasp_height, carry)
    start = pushed - (pushed_half + gap + stick_half_x) * direction
    end = goal - (pushed_half + stick_half_x) * direction
    start[2] = end[2] = sweep_height + below
    sweep_stick(arm, start, end, direction, carry, settle_steps)


def lower_and_release(arm: ScriptedArm, above: np.ndarray, down: np.ndarray, closing: Sequence[float],
                      carry_ignores_collision: bool) -> None:
    """Carry the held object to the TCP position ``above``, lower it to ``down`` (contact allowed), open the
    gripper, back up to ``above`` and let the scene settle (both motions are planned before either runs)."""
    execute_first_feasible_chain(arm, [[arm.top_down_pose(above, closing), arm.top_down_pose(down, closing)]],
                                 ignore_collision=(carry_ignores_collision, True))
    release_and_back_off(arm, above, closing, settle_steps=5)

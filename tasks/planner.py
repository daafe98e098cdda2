"""A thin layer over ManiSkill's mplib motion planner for the scripted demonstrators.

Every motion is a screw (straight-line in SE(3)) plan. mplib's sampling planners (RRT) and its random-restart IK
cannot be seeded from Python, so they are not used: with screw motions only, a demo is a deterministic function
of its seed. A motion that cannot be planned raises :class:`PlanningFailed`, and the demonstrator reports a
failed demo instead of silently continuing. Each motion is
annotated with its ignore-collision flag (RLBench semantics: True for motions that are meant to make contact, such
as a grasp approach, a push or a press) through the recorder's ``set_ignore_collision`` when there is one, and
the motions inside ``with arm.memory_decision():`` (the goal depends on the variation and the cue has been shown)
through its ``set_memory_decision``.

Every task presses its button from the same arm configuration: the arm goes home in joint space first, so the
robot at the cue (and after it) is the same in every variation of a seed and does not give the answer away.

On tasks whose ``PATH_INDEPENDENT_ARM`` is set (MemoryBench), every motion ends in the *canonical configuration* of
its goal pose: of the 7-DoF Panda's self-motion (the joint configurations that put the hand at that pose), the one
nearest the rest configuration ``REST_QPOS``. A screw plan alone ends wherever its path leaves the null space, so
after different paths to the same pose the joints differed by up to 0.1 rad, which every camera and the proprio
show: a memoryless policy read the variation off the arm. The plan is bent onto the canonical configuration along
its whole length, the hand's path unchanged (``ScriptedArm._to_canonical``), and the arm settles there before the
next motion. The same executor drives the demonstrators and closed-loop evaluation.
"""
from __future__ import annotations

import contextlib
import io
from typing import Callable, Sequence

import numpy as np
import sapien
import torch

from mani_skill.examples.motionplanning.panda.motionplanner import PandaArmMotionPlanningSolver

from sam2act_ms.geometry.rotation import quaternion_to_matrix

TOP_DOWN = np.array([0.0, 0.0, -1.0])
# The Panda's rest arm configuration in TableSceneBuilder (the "home" pose of every episode).
REST_QPOS = np.array([0.0, np.pi / 8, 0.0, -np.pi * 5 / 8, 0.0, np.pi * 3 / 4, np.pi / 4])
END_TOLERANCE = 1e-5  # m and rad: how close a plan's last configuration puts the TCP to its goal
END_NEWTON_STEPS = 10
SCREW_STEPS = (0.1, 0.097)  # rad: mplib's default joint step, then the retry's (see ScriptedArm._screw)
# The joint PD controller lags its target by up to 5e-3 rad at the end of a motion (measured 3.1e-3 and 4.6e-3 five
# steps after going home), by an amount that depends on the path. The arm is held on its target until it is this
# close (rad) before a gripper toggle or after going home, so that lag (the variation's path) is not frozen into a
# grasp or into the configuration the cue is given from.
SETTLE_TOLERANCE = 2e-5  # the loaded arm comes to rest 1.6e-5 rad off its target
SETTLE_AT_REST = 1e-6  # rad per control step: an arm held off its target by a contact is at rest when it moves less
MAX_SETTLE_STEPS = 100
CANONICAL_TOLERANCE = 1e-7  # rad: the null-space walk to the canonical configuration stops below this step
CANONICAL_ITERATIONS = 200
# A straight motion longer than this many control steps is treated as unplannable: a demo's motions take tens of
# steps, and a screw path whose time parameterization crawls (seen near a wrist singularity: 12,000 steps in four
# motions, 3.9 GB of recorded states) would otherwise stall a generation run on one seed.
MAX_MOTION_STEPS = 1000
# Near a singularity mplib's screw stepping crawls: thousands of joint steps of 0.1 rad each, whose time
# parameterization then ran for minutes. A normal straight motion takes 5-30 of them; past this many the walk is
# stopped and the motion counts as unplannable.
MAX_SCREW_WAYPOINTS = 500


class _ScrewWalkTooLong(Exception):
    pass


class _CountingWorld:
    """Stands in for mplib's planning world during one screw plan: mplib checks collisions once per joint step,
    so counting those calls stops the walk at ``MAX_SCREW_WAYPOINTS`` steps without changing its arithmetic."""

    def __init__(self, world):
        self._world, self._checks = world, 0

    def collide(self, *args, **kwargs):
        self._checks += 1
        if self._checks > MAX_SCREW_WAYPOINTS:
            raise _ScrewWalkTooLong
        return self._world.collide(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._world, name)


class PlanningFailed(RuntimeError):
    pass


class ScriptedArm:
    """Drives the env's Panda (control mode ``pd_joint_pos``) along planned motions."""

    def __init__(self, env, joint_vel_limits: float = 0.9, joint_acc_limits: float = 0.9):
        self.env = env
        self.base_env = env.unwrapped
        if self.base_env.control_mode != "pd_joint_pos":
            raise ValueError(f"demonstrators need control_mode='pd_joint_pos', got {self.base_env.control_mode!r}")
        self.solver = PandaArmMotionPlanningSolver(
            env, debug=False, vis=False, base_pose=self.base_env.agent.robot.pose,
            visualize_target_grasp_pose=False, print_env_info=False,
            joint_vel_limits=joint_vel_limits, joint_acc_limits=joint_acc_limits,
        )
        self.path_independent = bool(getattr(self.base_env, "PATH_INDEPENDENT_ARM", False))
        self._annotate = getattr(env, "set_ignore_collision", None)
        self._annotate_memory = getattr(env, "set_memory_decision", None)
        self._target = self._arm_qpos()  # the arm joint target last commanded

    def _arm_qpos(self) -> np.ndarray:
        return self.solver.robot.get_qpos()[0, :7].cpu().numpy()

    def _mark(self, ignore_collision: bool) -> None:
        if self._annotate is not None:
            self._annotate(ignore_collision)

    @contextlib.contextmanager
    def memory_decision(self, active: bool = True):
        """Marks the motions inside as going to a goal that depends on the variation (after the cue), if ``active``."""
        mark = self._annotate_memory if active else None
        if mark is not None:
            mark(True)
        try:
            yield
        finally:
            if mark is not None:
                mark(False)

    def move(self, pose: sapien.Pose, ignore_collision: bool = False, refine_steps: int = 5) -> None:
        self.execute(self.plan(pose), ignore_collision, refine_steps)

    def plan(self, pose: sapien.Pose, start: np.ndarray | None = None) -> dict:
        """A straight-line (screw) plan to ``pose`` from ``start`` (full qpos; default: the current one).

        The two-finger grasp is symmetric under a half turn about the approach axis: both are planned and the one
        that moves the joints least is taken (a wrist near its limit makes the other long, or impossible).
        Choosing by the plans, not by which succeeds first, keeps nearby start configurations on one branch. With
        ``path_independent`` each plan ends in its goal's canonical configuration (module docstring)."""
        if start is None:
            start = self.solver.robot.get_qpos()[0].cpu().numpy()
        flipped = pose * sapien.Pose(q=[0.0, 0.0, 0.0, 1.0])
        plans = [p for p in (self._screw(pose, start), self._screw(flipped, start)) if p is not None]
        if not plans:
            raise PlanningFailed(f"no plan to pose p={np.round(pose.p, 3)} q={np.round(pose.q, 3)} "
                                 f"(none, or none within {MAX_MOTION_STEPS} control steps)")
        return min(plans, key=lambda p: np.abs(p["position"][-1] - start[:7]).max() if len(p["position"]) else 0.0)

    def execute(self, plan: dict, ignore_collision: bool = False, refine_steps: int = 5) -> None:
        """Run ``plan``; with ``path_independent`` the arm then settles on its last configuration, so the joints at
        the next observation do not carry the controller's path-dependent lag."""
        self._mark(ignore_collision)
        if len(plan["position"]):  # an empty plan: the arm is already there (ManiSkill's follow_path would crash)
            self.solver.follow_path(plan, refine_steps=refine_steps)
            self._target = np.asarray(plan["position"][-1][:7], dtype=float)
            if self.path_independent:
                self.settle()

    def settle(self) -> int:
        """Hold the last joint target until the arm is within ``SETTLE_TOLERANCE`` of it, or at rest off it (a
        contact holds it back: it moved less than ``SETTLE_AT_REST`` in a step), at most ``MAX_SETTLE_STEPS``
        control steps; returns the steps taken."""
        previous = self._arm_qpos()
        for step in range(MAX_SETTLE_STEPS):
            if np.abs(previous - self._target).max() < SETTLE_TOLERANCE:
                return step
            self.env.step(np.hstack([self._target, self.solver.gripper_state]))
            now = self._arm_qpos()
            if step > 0 and np.abs(now - previous).max() < SETTLE_AT_REST:
                return step + 1
            previous = now
        return MAX_SETTLE_STEPS

    def _screw(self, pose: sapien.Pose, start: np.ndarray) -> dict | None:
        """mplib's screw plan to ``pose``, landed on it; None if there is none (or its walk is longer than
        ``MAX_SCREW_WAYPOINTS`` joint steps, or the motion longer than ``MAX_MOTION_STEPS`` control steps).

        mplib walks the screw in joint steps of ``qpos_step`` and reports a failure when its last, partial step is
        shorter than 1e-4 (twist norm), as it is when the distance falls just past a whole number of steps: the
        goal is then reached, not unreachable. A failed plan is tried once more with a slightly shorter step, which
        moves the remainder away from zero; a plan that succeeds at the first step is unchanged."""
        planning_pose = self.solver._transform_pose_for_planning(pose)
        goal = np.concatenate([planning_pose.p, planning_pose.q])
        for qpos_step in SCREW_STEPS:
            planner = self.solver.planner
            world, planner.planning_world = planner.planning_world, _CountingWorld(planner.planning_world)
            with contextlib.redirect_stdout(io.StringIO()):  # mplib prints planner failures to stdout
                try:
                    result = planner.plan_screw(
                        goal, start, qpos_step=qpos_step, time_step=self.base_env.control_timestep,
                        use_point_cloud=self.solver.use_point_cloud)
                except (RuntimeError, _ScrewWalkTooLong):  # RuntimeError: TOPP rejects degenerate paths
                    continue
                finally:
                    planner.planning_world = world
            if result["status"] == "Success" and len(result["position"]) <= MAX_MOTION_STEPS:
                landed = self._land_on_goal(result, start, self.solver.planner.transform_goal_to_wrt_base(goal))
                return self._to_canonical(landed, start) if self.path_independent else landed
        return None

    # ------------------------------------------------------------------ kinematics (mplib's pinocchio model)
    def _tcp_pose_in_base(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation matrix (3, 3)) of the TCP in the robot base frame at full qpos ``q``."""
        model = self.solver.planner.pinocchio_model
        model.compute_forward_kinematics(q)
        pose = model.get_link_pose(self.solver.planner.link_name_2_idx[self.solver.planner.move_group])
        return pose[:3], _rotation_matrix(pose[3:])

    def _arm_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, 7) body-frame Jacobian of the TCP with respect to the arm joints at full qpos ``q``."""
        model = self.solver.planner.pinocchio_model
        model.compute_full_jacobian(q)
        return model.get_link_jacobian(self.solver.planner.link_name_2_idx[self.solver.planner.move_group],
                                       local=True)[:, :7]

    def _onto_pose(self, q: np.ndarray, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, float]:
        """Newton steps (least-norm, so the null-space part of ``q`` is kept) that move full qpos ``q`` until its
        TCP is at (``position``, ``rotation``) in the base frame; returns (qpos, remaining error)."""
        q = q.copy()
        for _ in range(END_NEWTON_STEPS):
            reached, reached_rotation = self._tcp_pose_in_base(q)
            turn = reached_rotation.T @ rotation  # near the identity: its skew part is the rotation vector
            error = np.r_[reached_rotation.T @ (position - reached),
                          0.5 * np.array([turn[2, 1] - turn[1, 2], turn[0, 2] - turn[2, 0], turn[1, 0] - turn[0, 1]])]
            if np.abs(error).max() < END_TOLERANCE:
                return q, float(np.abs(error).max())
            q[:7] += np.linalg.pinv(self._arm_jacobian(q)) @ error
        return q, float(np.abs(error).max())

    def canonical_configuration(self, q: np.ndarray) -> np.ndarray | None:
        """The canonical configuration of the TCP pose at full qpos ``q``: walking the arm's self-motion (the null
        space of the TCP Jacobian), pose held, to the configuration nearest ``REST_QPOS``. Depends on the pose
        (and on the grasp branch the pose lies on), not on ``q`` within it. None when the walk leaves the joint
        limits or does not converge."""
        position, rotation = self._tcp_pose_in_base(q)
        limits = self.solver.planner.joint_limits[:7]
        q = q.copy()
        for _ in range(CANONICAL_ITERATIONS):
            jacobian = self._arm_jacobian(q)
            null = np.eye(7) - np.linalg.pinv(jacobian) @ jacobian
            step = null @ (REST_QPOS - q[:7])  # the tangent line's point nearest the rest configuration
            q[:7] += step
            q, error = self._onto_pose(q, position, rotation)
            if error >= END_TOLERANCE or (q[:7] < limits[:, 0]).any() or (q[:7] > limits[:, 1]).any():
                return None
            if np.abs(step).max() < CANONICAL_TOLERANCE:
                return q
        return None

    def _to_canonical(self, plan: dict, start: np.ndarray) -> dict:
        """``plan`` bent so that it ends in its last pose's canonical configuration: every waypoint keeps its TCP
        pose and moves along its self-motion by a share of the end's correction that grows smoothly from 0 to 1
        (smoothstep in time). Unchanged when there is no canonical configuration (then the end depends on the
        path, as without ``path_independent``)."""
        if not len(plan["position"]):
            return plan
        fingers = start[7:]
        end = np.r_[plan["position"][-1], fingers]
        canonical = self.canonical_configuration(end)
        if canonical is None:
            return plan
        correction = canonical[:7] - end[:7]
        times = plan["time"] - plan["time"][0]
        s = times / times[-1] if times[-1] > 0 else np.ones_like(times)
        share = s * s * (3.0 - 2.0 * s)
        limits = self.solver.planner.joint_limits[:7]
        positions = np.empty_like(plan["position"])
        for i, waypoint in enumerate(plan["position"]):
            q = np.r_[waypoint, fingers]
            position, rotation = self._tcp_pose_in_base(q)
            q[:7] += share[i] * correction
            q, error = self._onto_pose(q, position, rotation)
            if error >= END_TOLERANCE or (q[:7] < limits[:, 0]).any() or (q[:7] > limits[:, 1]).any():
                return plan
            positions[i] = q[:7]
        positions[-1] = canonical[:7]
        velocity = np.gradient(positions, times, axis=0) if len(times) > 1 and times[-1] > 0 else plan["velocity"]
        return dict(plan, position=positions, velocity=velocity)

    def _land_on_goal(self, plan: dict, start: np.ndarray, goal_in_base: np.ndarray) -> dict:
        """``plan`` with its end moved onto the goal pose.

        mplib integrates a screw in first-order Jacobian steps of 0.1 rad, so its last configuration leaves the TCP
        millimetres off the goal (9 mm after a 20 cm move), by an amount that depends on the path: a block set down
        there would rest where the path (the variation) put it and give the answer away. Newton steps on the
        forward kinematics (body-frame Jacobian) move the last configuration onto the goal."""
        if not len(plan["position"]):
            return plan
        q, error = self._onto_pose(np.r_[plan["position"][-1], start[7:]], goal_in_base[:3],
                                   _rotation_matrix(goal_in_base[3:]))
        limits = self.solver.planner.joint_limits[:7]
        if error >= END_TOLERANCE or (q[:7] < limits[:, 0]).any() or (q[:7] > limits[:, 1]).any():
            return plan  # the goal is not reachable exactly from here: keep mplib's end
        # Spread the correction over the whole motion (smoothstep in time: zero extra velocity at both ends), so
        # the arm does not stop short and then creep onto the goal (that would be one more keyframe).
        times = plan["time"] - plan["time"][0]
        s = times / times[-1] if times[-1] > 0 else np.ones_like(times)
        correction = q[:7] - plan["position"][-1]
        landed = dict(plan, position=plan["position"] + (s * s * (3.0 - 2.0 * s))[:, None] * correction)
        if times[-1] > 0:
            landed["velocity"] = plan["velocity"] + (6.0 * s * (1.0 - s) / times[-1])[:, None] * correction
        return landed

    def failed(self, error: PlanningFailed) -> bool:
        """Report a planning failure to the recorder (``note_failure``: the step and the planner's message, kept in
        the seed's failure record) and return False, the demonstrator's answer."""
        note = getattr(self.env, "note_failure", None)
        if note is not None:
            note(str(error))
        return False

    def go_home(self, max_joint_speed: float = 1.0) -> None:
        """Move the arm back to its rest configuration by smooth joint-space interpolation (free-space motion) and
        settle there, so it rests in the same configuration whatever it did before."""
        self._mark(False)
        start = self._arm_qpos()
        dt = self.base_env.control_timestep
        n = max(int(np.ceil(np.abs(REST_QPOS - start).max() / (max_joint_speed * dt))), 1)
        for i in range(1, n + 1):
            s = i / n
            s = s * s * (3.0 - 2.0 * s)  # smoothstep: zero velocity at both ends
            self.env.step(np.hstack([start + s * (REST_QPOS - start), self.solver.gripper_state]))
        self._target = REST_QPOS.copy()
        self.settle()

    def open_gripper(self) -> None:
        self._mark(False)
        self.settle()
        self.solver.open_gripper()

    def close_gripper(self) -> None:
        self._mark(False)
        self.settle()
        self.solver.close_gripper()

    def grasp_pose(self, approaching, closing, center) -> sapien.Pose:
        return self.base_env.agent.build_grasp_pose(np.asarray(approaching, dtype=float),
                                                    np.asarray(closing, dtype=float),
                                                    np.asarray(center, dtype=float))

    def top_down_pose(self, center, closing=(0.0, 1.0, 0.0)) -> sapien.Pose:
        return self.grasp_pose(TOP_DOWN, closing, center)

    def hover_and_descend(self, hover_at: Callable[[float], sapien.Pose], hovers: Sequence[float],
                          goal: sapien.Pose, hover_ignore_collision: bool = False) -> float:
        """Move to ``hover_at(h)`` and descend straight to ``goal`` (a contact motion: ignore-collision), for the
        first height ``h`` of ``hovers`` from which both plan.

        Both motions are planned before either runs (the descent from where the hover motion ends): a straight
        descent can fail from one hover configuration (a joint limit on the way) and work from another, and trying
        heights only on paper leaves no trace of the failed ones in the demo. Returns the height used.
        """
        failure: PlanningFailed | None = None
        for height in hovers:
            try:
                hover = self.plan(hover_at(height))
                start = self.solver.robot.get_qpos()[0].cpu().numpy()
                if len(hover["position"]):
                    start = np.r_[hover["position"][-1], start[7:]]
                descent = self.plan(goal, start)
            except PlanningFailed as e:
                failure = e
                continue
            self.execute(hover, hover_ignore_collision)
            self.execute(descent, ignore_collision=True)
            return height
        raise PlanningFailed(f"no straight descent to p={np.round(goal.p, 3)} from hovers {list(hovers)}: {failure}")

    def press(self, top: np.ndarray, depth: float, hovers: Sequence[float] = (0.10, 0.07, 0.13)) -> None:
        """Go home, close the gripper, hover over ``top``, push ``depth`` below it and lift back to the hover.

        Starting from the rest configuration makes the press (the memory cue) the same joint motion whatever
        the arm did before it. The straight lift leaves the button before the next motion starts: a long motion
        that began in contact could slow below the keyframe detector's tolerance as the button lets go, by an
        amount that varies with the scene, and so split into a variation-dependent number of keyframes."""
        self.go_home()
        self.close_gripper()
        hover = lambda h: self.top_down_pose(top + np.array([0.0, 0.0, h]))  # noqa: E731
        height = self.hover_and_descend(hover, hovers, self.top_down_pose(top - np.array([0.0, 0.0, depth])))
        self.move(hover(height), ignore_collision=True)


def _rotation_matrix(quaternion_wxyz: np.ndarray) -> np.ndarray:
    return quaternion_to_matrix(torch.from_numpy(np.asarray(quaternion_wxyz, dtype=np.float64))).numpy()


def reset_for_demo(env, seed: int, variation: int | None):
    # Reconfiguring rebuilds the physics scene, so a demo depends only on its seed, not on earlier episodes.
    options = {"reconfigure": True} if variation is None else {"reconfigure": True, "variation": int(variation)}
    return env.reset(seed=seed, options=options)


def final_success(env) -> bool:
    return bool(env.unwrapped.evaluate()["success"][0])

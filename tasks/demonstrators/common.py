"""A thin layer over ManiSkill's mplib motion planner for the scripted demonstrators.

Every motion is a screw (straight-line in SE(3)) plan. mplib's sampling planners (RRT) and its random-restart IK
cannot be seeded from Python, so they are not used: with screw motions only, a demo is a deterministic function
of its seed. A motion that cannot be planned raises :class:`PlanningFailed`, and the demonstrator reports a
failed demo instead of silently continuing. Each motion is
annotated with its ignore-collision flag (RLBench semantics: True for motions that are meant to make contact, such
as a grasp approach, a push or a press) through the recorder's ``set_ignore_collision`` when there is one.
"""
from __future__ import annotations

import contextlib
import io

import numpy as np
import sapien

from mani_skill.examples.motionplanning.panda.motionplanner import PandaArmMotionPlanningSolver

TOP_DOWN = np.array([0.0, 0.0, -1.0])
# The Panda's rest arm configuration in TableSceneBuilder (the "home" pose of every episode).
REST_QPOS = np.array([0.0, np.pi / 8, 0.0, -np.pi * 5 / 8, 0.0, np.pi * 3 / 4, np.pi / 4])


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
        self._annotate = getattr(env, "set_ignore_collision", None)

    def _mark(self, ignore_collision: bool) -> None:
        if self._annotate is not None:
            self._annotate(ignore_collision)

    def move(self, pose: sapien.Pose, ignore_collision: bool = False, refine_steps: int = 5) -> None:
        self._mark(ignore_collision)
        # mplib prints planner failures to stdout; keep demo generation's progress bar clean.
        # The two-finger grasp is symmetric under a half turn about the approach axis: if the pose as given is
        # out of reach along a straight line (a wrist joint limit), the flipped one usually is not.
        flipped = pose * sapien.Pose(q=[0.0, 0.0, 0.0, 1.0])
        with contextlib.redirect_stdout(io.StringIO()):
            for candidate in (pose, flipped):
                try:
                    plan = self.solver.move_to_pose_with_screw(candidate, dry_run=True)
                except RuntimeError:  # mplib's time parameterization rejects degenerate paths
                    plan = -1
                if plan != -1:
                    break
        if plan == -1:
            raise PlanningFailed(f"no plan to pose p={np.round(pose.p, 3)} q={np.round(pose.q, 3)}")
        if len(plan["position"]):  # an empty plan: the arm is already there (ManiSkill's follow_path would crash)
            self.solver.follow_path(plan, refine_steps=refine_steps)

    def go_home(self, max_joint_speed: float = 1.0, settle_steps: int = 5) -> None:
        """Move the arm back to its rest configuration by smooth joint-space interpolation (free-space motion)."""
        self._mark(False)
        start = self.solver.robot.get_qpos()[0, :7].cpu().numpy()
        dt = self.base_env.control_timestep
        n = max(int(np.ceil(np.abs(REST_QPOS - start).max() / (max_joint_speed * dt))), 1)
        for i in range(1, n + settle_steps + 1):
            s = min(i / n, 1.0)
            s = s * s * (3.0 - 2.0 * s)  # smoothstep: zero velocity at both ends
            self.env.step(np.hstack([start + s * (REST_QPOS - start), self.solver.gripper_state]))

    def open_gripper(self) -> None:
        self._mark(False)
        self.solver.open_gripper()

    def close_gripper(self) -> None:
        self._mark(False)
        self.solver.close_gripper()

    def grasp_pose(self, approaching, closing, center) -> sapien.Pose:
        return self.base_env.agent.build_grasp_pose(np.asarray(approaching, dtype=float),
                                                    np.asarray(closing, dtype=float),
                                                    np.asarray(center, dtype=float))

    def top_down_pose(self, center, closing=(0.0, 1.0, 0.0)) -> sapien.Pose:
        return self.grasp_pose(TOP_DOWN, closing, center)

    def press(self, top: np.ndarray, depth: float, hover: float = 0.10) -> None:
        """Close the gripper, hover over ``top`` and push ``depth`` below it; the next motion lifts off."""
        self.close_gripper()
        self.move(self.top_down_pose(top + np.array([0.0, 0.0, hover])))
        self.move(self.top_down_pose(top - np.array([0.0, 0.0, depth])), ignore_collision=True)


def reset_for_demo(env, seed: int, variation: int | None):
    # Reconfiguring rebuilds the physics scene, so a demo depends only on its seed, not on earlier episodes.
    options = {"reconfigure": True} if variation is None else {"reconfigure": True, "variation": int(variation)}
    return env.reset(seed=seed, options=options)


def final_success(env) -> bool:
    return bool(env.unwrapped.evaluate()["success"][0])

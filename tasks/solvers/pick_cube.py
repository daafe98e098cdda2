"""Reference demonstrator for ManiSkill's built-in PickCube-v1 (develops and tests the pipeline).

Top-down grasp: above the cube, down onto it, close, carry it to the goal, hold still until the env
reports success (PickCube also wants the robot static).
"""
from __future__ import annotations

import numpy as np
import sapien
from mani_skill.examples.motionplanning.panda.motionplanner import PandaArmMotionPlanningSolver

from tasks.recording.recorder import DemoRecorder
from tasks.solvers.registry import register_demonstrator

APPROACH_HEIGHT = 0.06
HOLD_STEPS = 10


def _closing_axis(cube_q: np.ndarray, tcp_closing: np.ndarray) -> np.ndarray:
    """Horizontal cube face normal closest to the gripper's current closing direction (least wrist turn)."""
    rotation = sapien.Pose(q=cube_q).to_transformation_matrix()[:3, :3]
    candidates = [rotation[:, 0], rotation[:, 1]]
    horizontal = [c - np.array([0.0, 0.0, c[2]]) for c in candidates]
    horizontal = [h / np.linalg.norm(h) for h in horizontal if np.linalg.norm(h) > 1e-6]
    best = max(horizontal, key=lambda h: abs(float(h @ tcp_closing)))
    return best if best @ tcp_closing >= 0 else -best


@register_demonstrator("PickCube-v1")
def solve_pick_cube(env: DemoRecorder, seed: int, variation: int | None) -> bool:
    if variation is not None:
        raise ValueError(f"PickCube-v1 has no variations, got variation={variation}")
    env.reset(seed=seed)
    base = env.unwrapped
    planner = PandaArmMotionPlanningSolver(
        env, debug=False, vis=False, base_pose=base.agent.robot.pose,
        visualize_target_grasp_pose=False, print_env_info=False,
    )
    cube_p = base.cube.pose.p[0].cpu().numpy()
    cube_q = base.cube.pose.q[0].cpu().numpy()
    tcp_closing = base.agent.tcp.pose.to_transformation_matrix()[0, :3, 1].cpu().numpy()
    approaching = np.array([0.0, 0.0, -1.0])
    grasp = base.agent.build_grasp_pose(approaching, _closing_axis(cube_q, tcp_closing), cube_p)
    above = sapien.Pose(grasp.p + np.array([0.0, 0.0, APPROACH_HEIGHT]), grasp.q)

    env.set_ignore_collision(False)
    if planner.move_to_pose_with_screw(above) == -1:
        return False
    env.set_ignore_collision(True)
    if planner.move_to_pose_with_screw(grasp) == -1:
        return False
    planner.close_gripper()
    env.set_ignore_collision(False)
    goal = sapien.Pose(base.goal_site.pose.p[0].cpu().numpy(), grasp.q)
    if planner.move_to_pose_with_screw(goal) == -1:
        return False
    hold = np.hstack([base.agent.robot.get_qpos()[0, :7].cpu().numpy(), planner.gripper_state])
    for _ in range(HOLD_STEPS):
        *_, info = env.step(hold)
        if bool(info["success"][0]):
            return True
    return False

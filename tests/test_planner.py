"""The demonstrators' motion layer (tasks/planner.py): plans that land on their goal, and planner failures."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import sapien
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from tasks.planner import REST_QPOS, SETTLE_TOLERANCE, PlanningFailed, ScriptedArm


@pytest.mark.parametrize("goal_xyz", [(0.02, 0.24, 0.05), (0.02, -0.04, 0.05), (-0.1, 0.1, 0.2), (0.1, -0.15, 0.1)])
def test_a_move_puts_the_tcp_on_its_goal(goal_xyz):
    """mplib's screw plans alone end 3-9 mm off (first-order steps): a block placed there rests where the path,
    not the goal, says. The executed move ends within 0.5 mm of the goal."""
    env = gym.make("RearrangeBlock-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    env.reset(seed=0)
    arm = ScriptedArm(env)
    goal = arm.top_down_pose(np.array(goal_xyz))
    arm.move(goal)
    error = env.unwrapped.agent.tcp.pose.p[0].numpy() - goal.p
    assert np.abs(error).max() < 0.0005, f"TCP {error * 1000} mm off the goal {goal_xyz}"
    env.close()


def test_an_empty_plan_leaves_the_arm_where_it_is(monkeypatch):
    env = gym.make("ReopenDrawer-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    env.reset(seed=0)
    arm = ScriptedArm(env)
    # the planner's answer when the target is the current pose: success with a path of no waypoints
    monkeypatch.setattr(arm.solver.planner, "plan_screw",
                        lambda *args, **kwargs: {"status": "Success", "position": np.zeros((0, 7)),
                                                 "velocity": np.zeros((0, 7))})
    before = env.unwrapped.elapsed_steps.clone()
    arm.move(arm.top_down_pose(np.array([0.0, -0.1, 0.2])))
    assert torch.equal(env.unwrapped.elapsed_steps, before)
    env.close()


def test_a_planner_error_is_a_planning_failure(monkeypatch):
    env = gym.make("ReopenDrawer-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    env.reset(seed=0)
    arm = ScriptedArm(env)

    def degenerate(*args, **kwargs):
        raise RuntimeError("Fail to parameterize path")  # what mplib's TOPP raises on a degenerate path

    monkeypatch.setattr(arm.solver.planner, "plan_screw", degenerate)
    with pytest.raises(PlanningFailed, match="no plan to pose"):
        arm.move(arm.top_down_pose(np.array([0.0, -0.1, 0.2])))
    env.close()


def test_a_screw_ending_just_past_a_whole_joint_step_is_planned():
    """mplib's screw planner reports a failure when its last, partial joint step is shorter than 1e-4 (twist
    norm). This start and goal are a ReopenDrawer lift from the pressed button (recorded from a demo that failed
    on it): mplib alone fails, and the arm plans it by retrying with a shorter step, ending on the goal."""
    env = gym.make("ReopenDrawer-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    env.reset(seed=0)
    arm = ScriptedArm(env)
    start = np.array([-0.45627617835998535, 0.6553133726119995, -0.11378519237041473, -1.9308714866638184,
                      0.13203905522823334, 2.5818018913269043, 0.12934699654579163, 0.0, 0.0])
    goal = sapien.Pose(p=[-0.09430023282766342, -0.3336283564567566, 0.14800000190734863], q=[0.0, 0.0, 1.0, 0.0])
    planner = arm.solver.planner
    planning_goal = arm.solver._transform_pose_for_planning(goal)
    planning_goal = np.r_[planning_goal.p, planning_goal.q]
    alone = planner.plan_screw(planning_goal, start.copy(), qpos_step=0.1, time_step=env.unwrapped.control_timestep)
    assert alone["status"] != "Success"

    plan = arm.plan(goal, start)
    tcp = planner.link_name_2_idx[planner.move_group]
    planner.pinocchio_model.compute_forward_kinematics(np.r_[plan["position"][-1], start[7:]])
    reached = planner.pinocchio_model.get_link_pose(tcp)
    assert np.abs(reached[:3] - planner.transform_goal_to_wrt_base(planning_goal)[:3]).max() < 1e-4
    env.close()


@pytest.mark.parametrize("goal_xyz", [(0.15, 0.1, 0.02), (-0.11, 0.1, 0.02)])
def test_the_arm_comes_home_to_the_same_configuration_from_anywhere(goal_xyz):
    """The cue is given from the rest configuration: going home must end there whatever the arm did before. The
    joint controller lags its target (five settle steps left it 3.1e-3 and 4.6e-3 rad off from these two places: the
    amount depends on the path); ``go_home`` holds the target until the arm is within ``SETTLE_TOLERANCE``."""
    env = gym.make("PutBlockBack-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    env.reset(seed=0)
    arm = ScriptedArm(env)
    arm.move(arm.top_down_pose(np.array(goal_xyz)))
    arm.go_home()
    qpos = env.unwrapped.agent.robot.get_qpos()[0, :7].numpy()
    assert np.abs(qpos - REST_QPOS).max() < 2 * SETTLE_TOLERANCE, (goal_xyz, qpos - REST_QPOS)
    env.close()


def _joints_after(env, waypoints: list[tuple[float, float, float]], path_independent: bool) -> np.ndarray:
    env.reset(seed=0)
    arm = ScriptedArm(env)
    arm.path_independent = path_independent
    for xyz in waypoints:
        arm.move(arm.top_down_pose(np.array(xyz)))
    return env.unwrapped.agent.robot.get_qpos()[0, :7].numpy()


def test_the_joints_at_a_pose_do_not_depend_on_the_path():
    """A 7-DoF arm reaches a pose in a whole family of configurations; where a screw plan leaves it depends on the
    path. On MemoryBench (the path is the variation) every motion ends in the pose's canonical configuration:
    two different ways to the same pose leave the same joints (measured 4e-5 rad; 0.06 rad without)."""
    env = gym.make("PutBlockBack-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    assert env.unwrapped.PATH_INDEPENDENT_ARM
    goal = (0.02, 0.10, 0.12)
    routes = ([(0.15, -0.15, 0.25), goal], [(-0.10, 0.25, 0.08), (0.05, 0.20, 0.15), goal])
    canonical = [_joints_after(env, route, path_independent=True) for route in routes]
    spread = np.abs(canonical[0] - canonical[1]).max()
    assert spread < 1e-3, spread
    raw = [_joints_after(env, route, path_independent=False) for route in routes]
    assert np.abs(raw[0] - raw[1]).max() > 10 * max(spread, 1e-4), "these routes should end apart without it"
    env.close()

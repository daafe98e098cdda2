"""MoveHanger-v1: success wants the hanger resting on the other pole, and the hanger hangs still on either pole
(state only)."""
from __future__ import annotations

import gymnasium as gym
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from mani_skill.utils.structs.pose import Pose
from tasks.colosseum.move_hanger import HANG_DEPTH, POLE_RADIUS


def _hang(u, target: bool) -> None:
    p = u.pole_point(target, HANG_DEPTH) + torch.tensor([0.0, 0.0, POLE_RADIUS])
    u.hanger.set_pose(Pose.create_from_pq(p, u.stand.pose.q))
    u.hanger.set_linear_velocity(torch.zeros(1, 3))
    u.hanger.set_angular_velocity(torch.zeros(1, 3))


def test_only_the_other_pole_counts_and_the_hanger_hangs_still():
    env = gym.make("MoveHanger-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    u = env.unwrapped
    for seed in (4, 5):
        env.reset(seed=seed)
        assert not bool(u.evaluate()["success"][0])
        _hang(u, target=True)
        rest = u.hanger.pose.p.clone()
        for _ in range(20):
            env.step(None)
        assert torch.allclose(u.hanger.pose.p, rest, atol=2e-3)
        assert bool(u.evaluate()["success"][0])
        _hang(u, target=False)
        assert not bool(u.evaluate()["success"][0])
    env.close()

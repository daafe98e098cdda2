"""PutMoneyInSafe-v1: success wants the money inside the named shelf's compartment and let go of (state only)."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from mani_skill.utils.structs.pose import Pose
from tasks.colosseum.put_money_in_safe import MONEY_HALF, ROOM


def _teleport(actor, xyz, q) -> None:
    actor.set_pose(Pose.create_from_pq(torch.as_tensor(np.asarray(xyz, dtype=np.float32))[None], q))
    actor.set_linear_velocity(torch.zeros(1, 3))
    actor.set_angular_velocity(torch.zeros(1, 3))


def test_only_the_named_shelf_counts():
    env = gym.make("PutMoneyInSafe-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    u = env.unwrapped
    env.reset(seed=4, options={"variation": 1})  # middle
    q = u.safe.pose.q
    named = u.compartment_center()[0].numpy()
    rest = named - [0.0, 0.0, ROOM / 2 - MONEY_HALF[2]]  # lying on the compartment's floor
    _teleport(u.money, rest, q)
    assert bool(u.evaluate()["success"][0])
    for other in (-1, 1):  # the bottom and the top compartments
        _teleport(u.money, rest + [0.0, 0.0, other * (ROOM + 0.01)], q)
        assert not bool(u.evaluate()["success"][0])
    axis = u.safe.pose.to_transformation_matrix()[0, :3, 0].numpy()
    _teleport(u.money, rest - axis * 0.15, q)  # in front of the safe, at the shelf's height
    assert not bool(u.evaluate()["success"][0])
    env.close()

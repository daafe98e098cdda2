"""WipeDesk-v1 (state only): the sponge wipes a spot only when it touches the desk over it, and the spots left
survive ``get_state_dict`` / ``set_state_dict``."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from mani_skill.utils.structs.pose import Pose
from tasks.colosseum.wipe_desk import DIRT_POINTS, SPONGE_HALF
from tasks.planner import REST_QPOS


@pytest.fixture(scope="module")
def env():
    env = gym.make("WipeDesk-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    yield env
    env.close()


def _sponge_over(u, spot: int, height: float) -> None:
    """Put the sponge (unturned) with its bottom ``height`` above the table, centred over spot ``spot``."""
    xy = u.dirt_xyz()[0, spot, :2]
    z = SPONGE_HALF[2] * u.object_scale("sponge") + height
    u.sponge.set_pose(Pose.create_from_pq(torch.tensor([[float(xy[0]), float(xy[1]), z]])))
    u.sponge.set_linear_velocity(torch.zeros(1, 3))
    u.sponge.set_angular_velocity(torch.zeros(1, 3))


def _step(env) -> None:
    env.step(np.r_[REST_QPOS, 1.0])


def test_the_sponge_wipes_only_touching_the_desk(env):
    u = env.unwrapped
    env.reset(seed=5)
    assert int(u.evaluate()["dirt_left"][0]) == DIRT_POINTS
    _sponge_over(u, 0, 0.03)  # held 3 cm above the spot: nothing is wiped
    _step(env)
    assert bool(u.dirt_left()[0, 0])
    _sponge_over(u, 0, 0.0)
    _step(env)
    assert not bool(u.dirt_left()[0, 0])
    assert u.dirt[0].pose.p[0, 2] < -0.1  # hidden under the table
    assert int(u.evaluate()["dirt_left"][0]) < DIRT_POINTS


def test_the_dirt_left_survives_set_state_dict(env):
    u = env.unwrapped
    env.reset(seed=6)
    _sponge_over(u, 3, 0.0)
    _step(env)
    state = u.get_state_dict()
    left, spots = u.dirt_left(), [s.pose.p.clone() for s in u.dirt]
    assert 0 < int(left.sum()) < DIRT_POINTS
    env.reset(seed=7)  # a fresh scene: every spot back, elsewhere
    assert bool(u.dirt_left().all())
    u.set_state_dict(state)
    assert torch.equal(u.dirt_left(), left)
    for spot, before in zip(u.dirt, spots):
        torch.testing.assert_close(spot.pose.p, before)
    assert int(u.evaluate()["dirt_left"][0]) == int(left.sum())
    _step(env)  # the restored sponge keeps wiping from there, and a wiped spot stays wiped
    assert not (u.dirt_left() & ~left).any()

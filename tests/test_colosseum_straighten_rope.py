"""StraightenRope-v1 (state only): the rope is a chain of capsules on two revolute joints each that comes to rest,
success wants each end on its own target, and the rope's state survives ``get_state_dict`` / ``set_state_dict``."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from mani_skill.utils.structs.pose import Pose
from tasks.colosseum.straighten_rope import RADIUS, SEGMENTS, SPAN
from tasks.planner import REST_QPOS


@pytest.fixture(scope="module")
def env():
    env = gym.make("StraightenRope-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    yield env
    env.close()


def _step(env, steps: int) -> None:
    for _ in range(steps):
        env.step(np.r_[REST_QPOS, 1.0])


def _segments(u) -> torch.Tensor:
    """(SEGMENTS, 3) segment centres, head first."""
    return torch.stack([u.rope.links_map[f"rope_{k}"].pose.p[0] for k in range(SEGMENTS)])


def _lay(u, xy, yaw: float, qpos: torch.Tensor) -> None:
    """Put the rope's head at ``xy`` heading ``yaw``, bent by ``qpos``, at rest."""
    q = torch.tensor([[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]], dtype=torch.float32)
    u.rope.set_root_pose(Pose.create_from_pq(torch.tensor([[float(xy[0]), float(xy[1]), RADIUS]]), q))
    u.rope.set_qpos(qpos[None])
    u.rope.set_qvel(torch.zeros(1, u.rope.max_dof))
    u.rope.set_root_linear_velocity(torch.zeros(1, 3))
    u.rope.set_root_angular_velocity(torch.zeros(1, 3))


def test_the_rope_is_a_chain_of_two_joint_links_and_comes_to_rest(env):
    u = env.unwrapped
    env.reset(seed=3)
    names = [j.name for j in u.rope.get_active_joints()]
    assert names[:4] == ["rope_yaw_1", "rope_pitch_1", "rope_yaw_2", "rope_pitch_2"]
    assert len(names) == 2 * (SEGMENTS - 1) and not u.rope.fixed_root_link.any()
    before = _segments(u)
    _step(env, 20)
    assert (_segments(u) - before).norm(dim=1).max() < 1e-3
    assert torch.allclose(_segments(u)[:, 2], torch.full((SEGMENTS,), RADIUS), atol=2e-3)  # on the table


def test_success_wants_each_end_on_its_own_target(env):
    u = env.unwrapped
    env.reset(seed=4)
    head, tail = u.head_target.pose.p[0], u.tail_target.pose.p[0]
    yaw = float(torch.atan2(tail[1] - head[1], tail[0] - head[0]))
    straight = torch.zeros(u.rope.max_dof)
    _lay(u, head[:2], yaw, straight)
    assert torch.allclose((_segments(u)[-1] - _segments(u)[0]).norm(), torch.tensor(SPAN), atol=1e-4)
    assert bool(u.evaluate()["success"][0])
    _lay(u, tail[:2], yaw + np.pi, straight)  # straight, but head and tail swapped
    assert not bool(u.evaluate()["success"][0])
    bent = straight.clone()
    bent[0::2] = 0.3  # curled: the head on its target, the tail off its own
    _lay(u, head[:2], yaw, bent)
    info = u.evaluate()
    assert bool(info["head_on_target"][0]) and not bool(info["tail_on_target"][0])


def test_the_rope_survives_set_state_dict(env):
    u = env.unwrapped
    env.reset(seed=5)
    _lay(u, (-0.05, -0.1), 0.4, torch.linspace(-0.5, 0.5, u.rope.max_dof))
    _step(env, 3)  # in motion
    state = u.get_state_dict()
    rope, segments = u.rope.get_state().clone(), _segments(u)  # root pose and velocity, qpos, qvel
    _step(env, 5)
    later = _segments(u)
    env.reset(seed=6)
    u.set_state_dict(state)
    torch.testing.assert_close(u.rope.get_state(), rope, atol=0.0, rtol=0.0)
    torch.testing.assert_close(_segments(u), segments)
    _step(env, 5)
    restored = _segments(u)
    u.set_state_dict(state)
    _step(env, 5)
    torch.testing.assert_close(_segments(u), restored, atol=0.0, rtol=0.0)  # a restored state always goes on alike
    # ... and as the original did, up to PhysX's contact caches (not part of any state: 10 capsules sliding on the
    # table drift 2.4 mm apart in 5 steps; 7e-5 m in the air)
    assert (restored - later).norm(dim=1).max() < 5e-3

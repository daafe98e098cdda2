"""ScoopWithSpatula-v1: the blade meets the cube but not the table, and a lifted cube counts only on a held spatula
(state only)."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from mani_skill.utils.structs.pose import Pose


def _collide(a, b) -> bool:
    """SAPIEN's rule for two collision shapes' groups (ids and ignore groups unused here)."""
    ga, gb = a.get_collision_groups(), b.get_collision_groups()
    return bool((ga[0] & gb[1]) or (ga[1] & gb[0]))


def test_blade_meets_the_cube_not_the_table_and_success_needs_the_spatula_held():
    env = gym.make("ScoopWithSpatula-v1", obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    u = env.unwrapped
    env.reset(seed=4)
    blade, *handle = u.spatula._bodies[0].collision_shapes
    cube = u.cube._bodies[0].collision_shapes[0]
    table = u.table_scene.table._bodies[0].collision_shapes[0]
    assert _collide(blade, cube) and not _collide(blade, table)
    assert all(_collide(h, table) for h in handle) and _collide(cube, table)
    rest = u.spatula.pose.p.clone()
    for _ in range(20):  # the spatula rests on its feet (the blade, off the table, does not hold it up)
        env.step(None)
    assert torch.allclose(u.spatula.pose.p, rest, atol=1e-3)
    over = u.blade_center()[0].numpy() + [0.0, 0.0, 0.08]
    u.cube.set_pose(Pose.create_from_pq(torch.as_tensor(np.asarray(over, dtype=np.float32))[None]))
    info = u.evaluate()
    assert bool(info["cube_lifted"][0]) and not bool(info["success"][0])  # lifted over the blade, spatula not held
    env.close()

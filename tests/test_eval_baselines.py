"""The random-pose baseline: reproducible per episode seed, inside the table-top layer, top-down."""
from __future__ import annotations

import pytest
import torch

from eval.baselines import TABLE_LAYER_HEIGHT, RandomPosePolicy
from sam2act_ms.geometry import DEFAULT_BOUNDS


def episode_actions(policy: RandomPosePolicy, seed: int, steps: int = 5) -> list[torch.Tensor]:
    policy.reset(seed)
    return [torch.cat([t.float().flatten() for t in policy.predict_keyframe({}, "").action()]) for _ in range(steps)]


def test_random_pose_episodes_repeat_per_seed_and_differ_between_seeds():
    policy = RandomPosePolicy()
    a, b, c = episode_actions(policy, 3), episode_actions(policy, 3), episode_actions(policy, 4)
    assert all(torch.equal(x, y) for x, y in zip(a, b))
    assert not all(torch.equal(x, y) for x, y in zip(a, c))


def test_random_poses_lie_in_the_table_layer_and_point_down():
    policy = RandomPosePolicy()
    policy.reset()
    for _ in range(200):
        prediction = policy.predict_keyframe({}, "")
        position, quaternion, gripper_open, ignore = prediction.action()
        assert prediction.coarse_position.isnan().all()  # no coarse branch
        x, y, z = position[0].tolist()
        assert DEFAULT_BOUNDS.lo[0] <= x <= DEFAULT_BOUNDS.hi[0] and DEFAULT_BOUNDS.lo[1] <= y <= DEFAULT_BOUNDS.hi[1]
        assert 0.0 <= z <= TABLE_LAYER_HEIGHT
        w, qx, qy, qz = quaternion[0].tolist()
        # the gripper's z axis after the rotation: third column of R(q); top-down means (0, 0, -1)
        z_axis = (2 * (qx * qz + w * qy), 2 * (qy * qz - w * qx), 1 - 2 * (qx * qx + qy * qy))
        assert z_axis == pytest.approx((0.0, 0.0, -1.0), abs=1e-6)
        assert gripper_open.dtype == torch.bool and ignore.dtype == torch.bool


def test_eval_random_needs_tasks(capsys):
    from eval.__main__ import main

    with pytest.raises(SystemExit) as e:
        main(["checkpoint=random", "episodes=1"])
    assert e.value.code == 2 and "checkpoint=random (the random-pose baseline) needs tasks" in capsys.readouterr().err

"""GetIceFromFridge-v1: success needs both RLBench conditions, the cup under the dispenser and the lever pushed."""
from __future__ import annotations

import numpy as np
import torch

from tests.test_colosseum_suite import _teleport, make_state_env


def test_success_needs_the_cup_under_the_dispenser_and_the_lever_pushed():
    env = make_state_env("GetIceFromFridge-v1")
    u = env.unwrapped
    env.reset(seed=4)
    hinge = u.lever_hinge()[0].numpy()
    yaw = float(u.fridge_frame()[1][0])
    out = np.array([np.cos(yaw), np.sin(yaw), 0.0])  # out of the fridge's door
    under = hinge + 0.03 * out + [0.0, 0.0, -0.10]  # in front of the lever, under the hood
    _teleport(u.cup, under)
    assert bool(u.evaluate()["cup_detected"][0]) and not bool(u.evaluate()["success"][0])
    u.fridge.set_qpos(torch.tensor([[0.1]]))
    assert bool(u.evaluate()["success"][0])
    _teleport(u.cup, under + [0.0, 0.0, -0.2])  # pushed, but the cup under the detector
    assert not bool(u.evaluate()["success"][0])
    env.close()

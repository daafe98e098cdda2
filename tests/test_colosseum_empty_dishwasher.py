"""EmptyDishwasher-v1: the plate counts as taken out only outside the dishwasher (open door and rack included) and
resting low on the table."""
from __future__ import annotations

import numpy as np

from tests.test_colosseum_suite import _teleport, make_state_env


def test_plate_must_leave_the_dishwasher_and_rest_on_the_table():
    env = make_state_env("EmptyDishwasher-v1")
    u = env.unwrapped
    env.reset(seed=4)
    origin, yaw = u.frame()
    origin, yaw = origin[0].numpy(), float(yaw[0])
    out = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    assert bool(u.evaluate()["plate_in_dishwasher"][0])
    _teleport(u.plate, origin + 0.15 * out + [0.0, 0.0, 0.01])  # on the (open) door's footprint
    assert not bool(u.evaluate()["success"][0])
    side = np.array([-out[1], out[0], 0.0])
    _teleport(u.plate, origin + 0.1 * out + 0.3 * side + [0.0, 0.0, 0.01])
    assert bool(u.evaluate()["success"][0])
    _teleport(u.plate, origin + 0.1 * out + 0.3 * side + [0.0, 0.0, 0.3])  # beside it, but in the air
    assert not bool(u.evaluate()["success"][0])
    env.close()

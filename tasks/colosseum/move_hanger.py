"""MoveHanger-v1 (RLBench / The Colosseum ``move_hanger``): move the clothes hanger from its pole onto the other one.

A stand beyond the table's middle (a board 40 cm tall and 50 cm wide on a base plate) carries two horizontal poles
(1.6 cm thick, 16 cm long, 32 cm above the table, 30 cm apart) pointing at the robot. A clothes hanger (20 cm wide,
15 cm tall, in the plane across the poles) hangs on one of them by its hook, a closed eye (2.6 x 4 cm inside) round
the pole, 9 cm out from the board; the hanger can leave a pole only over its free end.
Randomizations: the stand's position (x in [0.14, 0.18], y in [-0.03, 0.03]) and yaw (+-0.15 rad); which pole the
hanger starts on.
Success (RLBench: the hanger is detected by the other pole's sensor and nothing is grasped): the hanger's eye rests
on the other pole (the eye's top bar less than 1.5 cm from it sideways, resting on it, between its free end and the
board) and the hanger is not grasped.
Deviation from RLBench: a clothes hanger's hook is open (lifted off one pole and hooked over the other); this one's
hook is a closed eye (a box-primitive frame rests more steadily than a curled hook), slid off and on over the poles'
free ends.
"""
from __future__ import annotations

import numpy as np
import sapien
import torch

from mani_skill.utils.registration import register_env

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import (ColosseumEnv, add_box, add_cylinder, build_dynamic, build_fixture, material, place,
                                  rotate_z)

POLE_RADIUS, POLE_LENGTH, POLE_HEIGHT, POLE_GAP = 0.008, 0.16, 0.32, 0.30
BOARD_HALF = (0.01, 0.25, 0.20)  # the stand's board (x thickness, y width, z height) half extents
BASE_HALF = (0.07, 0.25, 0.006)
HANG_DEPTH = 0.09  # the hanger's plane from the board's front face, along the pole
EYE_IN_HALF = (0.013, 0.02)  # the eye's inside half width (across the pole) and half height
WIRE, THICK = 0.003, 0.005  # half thickness of the hanger's wire in its plane, and across it
SHOULDER_DROP, HALF_WIDTH, NECK = 0.07, 0.10, 0.03
STAND_X, STAND_Y, STAND_YAW = (0.14, 0.18), (-0.03, 0.03), (-0.15, 0.15)
ALONG_X = sapien.Pose()  # SAPIEN cylinders run along x: the poles' axis
ON_POLE_SIDEWAYS, ON_POLE_ABOVE = 0.015, 0.015
HANGER_DENSITY = 600.0


def _stand_parts(builder) -> None:
    """The stand's frame: origin on the table under the board's front face centre; the poles point along -x."""
    wood, metal = material((0.5, 0.36, 0.22), 0.8), material((0.7, 0.7, 0.72), 0.3, 0.8)
    add_box(builder, (BOARD_HALF[0], 0, 2 * BASE_HALF[2] + BOARD_HALF[2]), BOARD_HALF, wood)
    add_box(builder, (BOARD_HALF[0], 0, BASE_HALF[2]), BASE_HALF, wood)
    for sy in (-1, 1):
        add_cylinder(builder, (-POLE_LENGTH / 2, sy * POLE_GAP / 2, POLE_HEIGHT), POLE_RADIUS, POLE_LENGTH / 2, metal,
                     axis=ALONG_X)
        add_cylinder(builder, (-POLE_LENGTH, sy * POLE_GAP / 2, POLE_HEIGHT), POLE_RADIUS + 0.002, 0.004, metal,
                     axis=ALONG_X)  # a knob at the free end


def _hanger_parts(builder) -> None:
    """The hanger's frame: origin at the middle of the eye's top bar's underside (where it rests on a pole), the
    hanger in the y-z plane."""
    plastic = material((0.15, 0.35, 0.75), 0.5)
    w, h = EYE_IN_HALF

    def bar(a, b) -> None:  # a wire from (y, z) point a to b
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        mid, d = (a + b) / 2, b - a
        angle = np.arctan2(d[1], d[0])
        q = (np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0)  # turns local y towards local z about x
        pose, half = sapien.Pose([0, mid[0], mid[1]], q), [THICK, np.linalg.norm(d) / 2 + WIRE, WIRE]
        builder.add_box_collision(pose, half_size=half, density=HANGER_DENSITY)
        builder.add_box_visual(pose, half_size=half, material=plastic)

    top, bottom = WIRE, -2 * h - WIRE  # the eye's top and bottom bars (centre lines)
    bar((-w - WIRE, top), (w + WIRE, top))
    bar((-w - WIRE, bottom), (w + WIRE, bottom))
    for sy in (-1, 1):
        bar((sy * (w + WIRE), top), (sy * (w + WIRE), bottom))
    neck = bottom - NECK
    bar((0.0, bottom), (0.0, neck))
    foot = neck - SHOULDER_DROP
    for sy in (-1, 1):
        bar((0.0, neck), (sy * HALF_WIDTH, foot))
    bar((-HALF_WIDTH, foot), (HALF_WIDTH, foot))


@register_env("MoveHanger-v1", max_episode_steps=500)
class MoveHangerEnv(ColosseumEnv):
    INSTRUCTION = "move hanger onto the other pole"

    def _load_task_objects(self, options: dict) -> None:
        self.stand = build_fixture(self.scene, "stand", _stand_parts, (0.16, 0.0, 0.0))
        self.hanger = build_dynamic(self.scene, "hanger", _hanger_parts,
                                    (0.16 - HANG_DEPTH, POLE_GAP / 2, POLE_HEIGHT + POLE_RADIUS))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        stand = self.uniform_position(env_idx, STAND_X, STAND_Y)
        yaw = self.uniform(env_idx, *STAND_YAW)
        place(self.stand, stand, yaw_quaternion(yaw))
        if not hasattr(self, "_start_pole"):
            self._start_pole = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
        self._start_pole[env_idx] = (self.uniform(env_idx, 0.0, 1.0) < 0.5).long()
        hanger = self._pole_point(stand, yaw, self._start_pole[env_idx], HANG_DEPTH)
        hanger[:, 2] += POLE_RADIUS
        place(self.hanger, hanger, yaw_quaternion(yaw))

    def _pole_point(self, stand: torch.Tensor, yaw: torch.Tensor, pole: torch.Tensor, depth: float) -> torch.Tensor:
        """(B, 3) world point on the axis of pole ``pole`` (0: +y, 1: -y in the stand's frame), ``depth`` out from
        the board."""
        local = torch.stack([torch.full_like(yaw, -depth), (1 - 2 * pole.float()) * POLE_GAP / 2], dim=1)
        xy = stand[:, :2] + rotate_z(local, yaw)
        return torch.cat([xy, torch.full_like(yaw, POLE_HEIGHT)[:, None] + stand[:, 2:]], dim=1)

    def stand_yaw(self) -> torch.Tensor:
        q = self.stand.pose.q
        return 2 * torch.atan2(q[:, 3], q[:, 0])

    def pole_point(self, target: bool, depth: float) -> torch.Tensor:
        """(num_envs, 3) world point on the axis of the target pole (the other one; ``target=False``: the start
        pole), ``depth`` out from the board."""
        pole = 1 - self._start_pole if target else self._start_pole
        return self._pole_point(self.stand.pose.p, self.stand_yaw(), pole, depth)

    def get_state_dict(self) -> dict:
        state = super().get_state_dict()
        state["task"]["start_pole"] = self._start_pole.clone()
        return state

    def set_state_dict(self, state: dict, env_idx: torch.Tensor | None = None) -> None:
        start = state.get("task", {}).get("start_pole")
        super().set_state_dict(state, env_idx)
        if start is not None:
            self._start_pole[slice(None) if env_idx is None else env_idx] = torch.as_tensor(start, device=self.device)

    def evaluate(self) -> dict[str, torch.Tensor]:
        yaw = self.stand_yaw()
        base = self.pole_point(True, 0.0)  # where the target pole leaves the board
        d = self.hanger.pose.p - base
        d = torch.cat([rotate_z(d[:, :2], -yaw), d[:, 2:]], dim=1)  # in the stand's frame
        on = ((d[:, 1].abs() < ON_POLE_SIDEWAYS) & (d[:, 2] > 0.0) & (d[:, 2] < POLE_RADIUS + ON_POLE_ABOVE)
              & (d[:, 0] < -0.01) & (d[:, 0] > -POLE_LENGTH + 0.01))
        return dict(success=on & ~self.agent.is_grasping(self.hanger), variation=self._variation.clone())

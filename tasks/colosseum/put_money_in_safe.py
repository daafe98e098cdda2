"""PutMoneyInSafe-v1 (RLBench / The Colosseum ``put_money_in_safe``): put the stack of money on the named shelf of
the safe.

A safe (20 cm deep, 28 cm wide, 34 cm tall; 1.2 cm walls) stands beyond the table's middle with its open front
towards the robot and its door swung open (150 degrees, to the robot's right); two 1 cm shelves split its inside
into three compartments 9.9 cm tall (bottom, middle, top; floors 1.2, 12.1 and 22.9 cm above the table). A stack of
banknotes (18 x 7 x 2.4 cm) lies flat on the table at the robot's left, its long side pointing at the safe.
Randomizations: the safe's position (x in [0.16, 0.20], y in [-0.12, -0.06]) and yaw (+-0.2 rad); the money's
position (x in [-0.14, -0.08], y in [0.08, 0.18]) and yaw (+-0.3 rad).
Variations: the shelf (bottom, middle, top).
Success (RLBench: the money is detected by the named shelf's sensor and nothing is grasped): the money's centre is
inside the named compartment (between its front and back, its side walls, its floor and ceiling) and the money is
not grasped.
Deviation from RLBench: RLBench's safe, scaled to the Panda, would need compartments taller than the hand; this safe
keeps RLBench's three compartments at a size the Panda reaches, so the demonstrator only slides the money in: it
grasps the stack top-down near its end, pushes the rest into the compartment with the hand outside the safe, lets
go and pushes the stack's end in with the closed fingers (see tasks/solvers/colosseum/put_money.py).
"""
from __future__ import annotations

import numpy as np
import sapien
import sapien.physx as physx
import torch

from mani_skill.utils.registration import register_env

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import (ColosseumEnv, add_box, add_cylinder, build_dynamic, build_fixture, in_box,
                                  material, place, rotate_z)

DEPTH, WIDTH, HEIGHT, WALL, SHELF = 0.20, 0.28, 0.34, 0.012, 0.01  # the safe (outer) and its panels
ROOM = (HEIGHT - 2 * WALL - 2 * SHELF) / 3  # a compartment's clear height
DOOR_OPEN = float(np.deg2rad(150.0))
MONEY_HALF = (0.09, 0.035, 0.012)  # half length (along its local x), width and thickness
MONEY_DENSITY = 300.0  # kg/m^3: a 0.09 kg stack
GRIPPY = physx.PhysxMaterial(0.9, 0.9, 0.0)  # paper's grip, so the stack does not turn in the fingers
SAFE_X, SAFE_Y, SAFE_YAW = (0.16, 0.20), (-0.12, -0.06), (-0.2, 0.2)
MONEY_X, MONEY_Y, MONEY_YAW = (-0.14, -0.08), (0.08, 0.18), (-0.3, 0.3)


def shelf_floor(k: int) -> float:
    """Height above the safe's base of compartment ``k``'s floor (0 bottom, 1 middle, 2 top)."""
    return WALL + k * (ROOM + SHELF)


def _safe_parts(builder) -> None:
    """The safe's frame: origin on the table under its centre, x from the open front into it."""
    steel = material((0.3, 0.32, 0.35), 0.4, 0.6)
    inside = material((0.55, 0.55, 0.5), 0.7)
    dark = material((0.1, 0.1, 0.1), 0.4, 0.5)
    d, w, h = DEPTH / 2, WIDTH / 2, HEIGHT / 2
    add_box(builder, (0, 0, WALL / 2), (d, w, WALL / 2), steel)  # base
    add_box(builder, (0, 0, HEIGHT - WALL / 2), (d, w, WALL / 2), steel)  # top
    add_box(builder, (d - WALL / 2, 0, h), (WALL / 2, w, h), steel)  # back
    for sy in (-1, 1):
        add_box(builder, (0, sy * (w - WALL / 2), h), (d, WALL / 2, h), steel)
    for k in (1, 2):  # the shelves between the compartments
        add_box(builder, (WALL / 2, 0, shelf_floor(k) - SHELF / 2), (d - WALL / 2, w - WALL, SHELF / 2), inside)
    # The door: hinged on the front's right edge (-y), swung open by DOOR_OPEN (towards the robot, then outwards).
    hinge = np.array([-d, -w])
    along = np.array([-np.sin(DOOR_OPEN), np.cos(DOOR_OPEN)])  # from the hinge across the closed front, turned
    centre = hinge + along * w
    yaw = np.arctan2(along[1], along[0]) - np.pi / 2
    q = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    add_box(builder, (centre[0], centre[1], h), (WALL, w, h), steel, q=q)
    outer = np.array([-np.cos(yaw), -np.sin(yaw)])  # the door's outside face normal
    dial = centre + outer * (WALL + 0.006)
    add_cylinder(builder, (dial[0], dial[1], h + 0.05), 0.03, 0.006, dark, collision=False,
                 axis=sapien.Pose(q=q))
    handle = centre + outer * (WALL + 0.015) + along * 0.06
    add_box(builder, (handle[0], handle[1], h - 0.04), (0.01, 0.01, 0.04), dark, collision=False, q=q)


def _money_parts(builder, scale: float) -> None:
    paper, band = material((0.45, 0.62, 0.4), 0.9), material((0.85, 0.8, 0.6), 0.8)
    half = [m * scale for m in MONEY_HALF]
    builder.add_box_collision(sapien.Pose(), half_size=half, material=GRIPPY, density=MONEY_DENSITY)
    builder.add_box_visual(sapien.Pose(), half_size=half, material=paper)
    add_box(builder, (0, 0, 0), (0.012, MONEY_HALF[1] + 0.0005, MONEY_HALF[2] + 0.0005), band, scale,
            collision=False)  # the paper band round the stack


@register_env("PutMoneyInSafe-v1", max_episode_steps=400)
class PutMoneyInSafeEnv(ColosseumEnv):
    VARIATION_NAMES = ("bottom", "middle", "top")
    INSTRUCTION = "put the money away in the safe on the {} shelf"

    def _load_task_objects(self, options: dict) -> None:
        self.safe = build_fixture(self.scene, "safe", _safe_parts, (0.18, -0.09, 0.0))
        s = self.object_scale("money")
        self.money = build_dynamic(self.scene, "money", lambda b: _money_parts(b, s), (-0.11, 0.13, MONEY_HALF[2] * s))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        safe = self.uniform_position(env_idx, SAFE_X, SAFE_Y)
        place(self.safe, safe, yaw_quaternion(self.uniform(env_idx, *SAFE_YAW)))
        money = self.uniform_position(env_idx, MONEY_X, MONEY_Y, MONEY_HALF[2] * self.object_scale("money"))
        place(self.money, money, yaw_quaternion(self.uniform(env_idx, *MONEY_YAW)))

    def safe_yaw(self) -> torch.Tensor:
        q = self.safe.pose.q
        return 2 * torch.atan2(q[:, 3], q[:, 0])

    def compartment_center(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the named compartment's inside."""
        yaw = self.safe_yaw()
        offset = rotate_z(torch.tensor([[WALL / 2, 0.0]], device=self.device).expand(len(yaw), 2), yaw)
        floor = torch.tensor([shelf_floor(k) for k in range(3)], device=self.device)[self._variation]
        return torch.cat([self.safe.pose.p[:, :2] + offset, (self.safe.pose.p[:, 2] + floor + ROOM / 2)[:, None]],
                         dim=1)

    def evaluate(self) -> dict[str, torch.Tensor]:
        half = ((DEPTH - WALL) / 2, WIDTH / 2 - WALL, ROOM / 2)
        inside = in_box(self.money.pose.p, self.compartment_center(), half, self.safe_yaw())
        return dict(success=inside & ~self.agent.is_grasping(self.money), variation=self._variation.clone())

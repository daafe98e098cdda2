"""InsertOntoSquarePeg-v1 (RLBench / The Colosseum ``insert_onto_square_peg``): put the square ring onto the
spoke of the named colour.

A base plate carries three square spokes (3.2 cm wide, 10 cm tall, 11 cm apart; red, green and blue); a square
ring (9 cm outside, 6.2 cm hole, 2 cm thick) lies on the table at the robot's left.
Randomizations: the plate's position (x in [0.06, 0.12], y in [-0.16, -0.08]); the order of the colours along
it; the ring's position (x in [-0.06, 0.04], y in [0.14, 0.22]) and yaw (+-0.5 rad).
Variations: the spoke's colour (red, green, blue).
Success (RLBench: the ring is detected around the spoke): the ring's centre is within 2.2 cm of the named
spoke's axis and below the spoke's top by more than 2 cm.
"""
from __future__ import annotations

import torch

from mani_skill.utils.registration import register_env

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import COLORS, ColosseumEnv, add_box, build_dynamic, build_fixture, material, place

PLATE_HALF = (0.05, 0.17, 0.01)
SPOKE_HALF, SPOKE_HEIGHT, SPOKE_GAP = 0.016, 0.10, 0.11
RING_OUTER, RING_INNER, RING_HALF_HEIGHT = 0.045, 0.031, 0.01  # half sizes
PLATE_X, PLATE_Y = (0.06, 0.12), (-0.16, -0.08)
RING_X, RING_Y, RING_YAW = (-0.06, 0.04), (0.14, 0.22), (-0.5, 0.5)
AROUND_XY = 0.022  # the hole leaves the spoke 1.5 cm each side (2.1 cm along a diagonal)
BELOW_TOP = 0.02


def _ring_parts(builder, scale: float) -> None:
    mat = material((0.85, 0.75, 0.2), 0.5)
    bar = (RING_OUTER + RING_INNER) / 2
    half_w = (RING_OUTER - RING_INNER) / 2
    for sx in (-1, 1):
        add_box(builder, (sx * bar, 0, 0), (half_w, RING_OUTER, RING_HALF_HEIGHT), mat, scale)
    for sy in (-1, 1):
        add_box(builder, (0, sy * bar, 0), (RING_INNER, half_w, RING_HALF_HEIGHT), mat, scale)


@register_env("InsertOntoSquarePeg-v1", max_episode_steps=400)
class InsertOntoSquarePegEnv(ColosseumEnv):
    VARIATION_NAMES = ("red", "green", "blue")
    INSTRUCTION = "put the ring on the {} spoke"

    def _load_task_objects(self, options: dict) -> None:
        s = self.object_scale("plate")
        self.plate = build_fixture(self.scene, "plate", lambda b: add_box(b, (0, 0, PLATE_HALF[2]), PLATE_HALF,
                                                                         material((0.45, 0.3, 0.2), 0.7), s),
                                  (0.1, -0.1, 0.0))
        self.spokes = []
        for k, name in enumerate(self.VARIATION_NAMES):
            sk = self.object_scale(f"spoke_{k}")
            self.spokes.append(build_fixture(
                self.scene, f"spoke_{k}",
                lambda b, sk=sk, name=name: add_box(b, (0, 0, SPOKE_HEIGHT / 2), (SPOKE_HALF, SPOKE_HALF, SPOKE_HEIGHT / 2),
                                                    material(COLORS[name], 0.5), sk),
                (0.1, -0.1 + (k - 1) * SPOKE_GAP, 2 * PLATE_HALF[2] * s)))
        r = self.object_scale("ring")
        self.ring = build_dynamic(self.scene, "ring", lambda b: _ring_parts(b, r), (0.0, 0.16, RING_HALF_HEIGHT * r))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        plate = self.uniform_position(env_idx, PLATE_X, PLATE_Y)
        place(self.plate, plate)
        if not hasattr(self, "_slot"):
            self._slot = torch.zeros(self.num_envs, len(self.spokes), dtype=torch.long, device=self.device)
        self._slot[env_idx] = self.permutation(env_idx, len(self.spokes))  # colour k stands in slot [k]
        for k, spoke in enumerate(self.spokes):
            xyz = plate.clone()
            xyz[:, 1] += (self._slot[env_idx, k] - 1).float() * SPOKE_GAP * self.object_scale("plate")
            xyz[:, 2] = 2 * PLATE_HALF[2] * self.object_scale("plate")
            place(spoke, xyz)
        ring = self.uniform_position(env_idx, RING_X, RING_Y, RING_HALF_HEIGHT * self.object_scale("ring"))
        place(self.ring, ring, yaw_quaternion(self.uniform(env_idx, *RING_YAW)))

    def spoke_top(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the named spoke's top face."""
        base = torch.stack([s.pose.p for s in self.spokes], dim=1)[torch.arange(self.num_envs), self._variation]
        height = torch.tensor([SPOKE_HEIGHT * self.object_scale(f"spoke_{k}") for k in range(len(self.spokes))],
                              device=self.device)[self._variation]
        return base + torch.stack([torch.zeros_like(height), torch.zeros_like(height), height], dim=1)

    def evaluate(self) -> dict[str, torch.Tensor]:
        d = self.ring.pose.p - self.spoke_top()
        around = (torch.linalg.norm(d[:, :2], dim=1) < AROUND_XY) & (d[:, 2] < -BELOW_TOP)
        return dict(success=around, variation=self._variation.clone())

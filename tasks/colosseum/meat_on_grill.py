"""MeatOnGrill-v1 (RLBench / The Colosseum ``meat_on_grill``): put the named piece of meat on the grill.

A grill (a box body with a dark grate on top, 10 cm high) stands at the robot's right; a chicken drumstick
(a cylinder lying along y) and a steak (a flat slab, long along y) lie on the table at its left.
Randomizations: the grill's position (x in [0.04, 0.12], y in [-0.24, -0.16]) and yaw (+-0.3 rad); the two
pieces' positions (x in [-0.06, 0.10] each, y in [0.04, 0.22], 11-15 cm apart in y) and their order.
Variations: which meat (chicken, steak).
Success (RLBench: the meat is detected on the grill): the named meat's centre is over the grate (inset 2 cm),
resting on it (less than 4 cm above the grate) and not grasped.
"""
from __future__ import annotations

import sapien
import torch

from mani_skill.utils.registration import register_env

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import (ColosseumEnv, add_box, add_cylinder, build_dynamic, build_fixture, in_box,
                                  material, place)

GRILL_HALF = (0.11, 0.15, 0.05)  # body half extents; the grate is the body's top face at z = 0.10
GRILL_X, GRILL_Y, GRILL_YAW = (0.04, 0.12), (-0.24, -0.16), (-0.3, 0.3)
CHICKEN_RADIUS, CHICKEN_HALF_LENGTH = 0.022, 0.045
STEAK_HALF = (0.03, 0.045, 0.01)
MEAT_X, MEAT_Y = (-0.06, 0.10), (0.04, 0.22)
MEAT_GAP = 0.11
ALONG_Y = sapien.Pose(q=[0.7071068, 0.0, 0.0, 0.7071068])  # turns a SAPIEN cylinder (along x) to lie along y
ON_GRILL_ABOVE = 0.04


def _grill_parts(builder, scale: float) -> None:
    body, grate = material((0.12, 0.12, 0.13), 0.5, 0.3), material((0.35, 0.35, 0.37), 0.3, 0.8)
    add_box(builder, (0, 0, GRILL_HALF[2]), GRILL_HALF, body, scale)
    for k in range(-6, 7):  # grate bars (visual only): along x across the top
        add_box(builder, (0, k * 0.022, 2 * GRILL_HALF[2] + 0.002), (GRILL_HALF[0] - 0.01, 0.004, 0.002), grate,
                scale, collision=False)


@register_env("MeatOnGrill-v1", max_episode_steps=400)
class MeatOnGrillEnv(ColosseumEnv):
    VARIATION_NAMES = ("chicken", "steak")
    INSTRUCTION = "put the {} on the grill"

    def _load_task_objects(self, options: dict) -> None:
        self.grill = build_fixture(self.scene, "grill", lambda b: _grill_parts(b, self.object_scale("grill")),
                                  (0.08, -0.2, 0.0))
        s = self.object_scale("chicken")
        chicken = material((0.85, 0.6, 0.35), 0.7)
        self.chicken = build_dynamic(
            self.scene, "chicken",
            lambda b: add_cylinder(b, (0, 0, 0), CHICKEN_RADIUS, CHICKEN_HALF_LENGTH, chicken, s,
                                   axis=ALONG_Y),
            (0.0, 0.1, CHICKEN_RADIUS * s))
        s = self.object_scale("steak")
        self.steak = build_dynamic(self.scene, "steak",
                                   lambda b: add_box(b, (0, 0, 0), STEAK_HALF, material((0.5, 0.12, 0.1), 0.8), s),
                                   (0.0, 0.2, STEAK_HALF[2] * s))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        grill = self.uniform_position(env_idx, GRILL_X, GRILL_Y)
        place(self.grill, grill, yaw_quaternion(self.uniform(env_idx, *GRILL_YAW)))
        # Two spots side by side in y, MEAT_GAP to MEAT_GAP + 4 cm apart, in either order.
        y0 = self.uniform(env_idx, MEAT_Y[0], MEAT_Y[1] - MEAT_GAP - 0.04)
        first = torch.stack([self.uniform(env_idx, *MEAT_X), y0], dim=1)
        second = torch.stack([self.uniform(env_idx, *MEAT_X), y0 + self.uniform(env_idx, MEAT_GAP, MEAT_GAP + 0.04)],
                             dim=1)
        swap = self.uniform(env_idx, 0.0, 1.0) < 0.5
        spots = torch.where(swap[:, None, None], torch.stack([second, first], 1), torch.stack([first, second], 1))
        for k, (meat, z) in enumerate(((self.chicken, CHICKEN_RADIUS * self.object_scale("chicken")),
                                       (self.steak, STEAK_HALF[2] * self.object_scale("steak")))):
            xyz = torch.cat([spots[:, k], torch.full((b, 1), z, device=self.device)], dim=1)
            place(meat, xyz)

    def meat(self, k: int):
        return (self.chicken, self.steak)[k]

    def grate_center(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the grate (the grill's top face)."""
        p = self.grill.pose.p.clone()
        p[:, 2] = 2 * GRILL_HALF[2] * self.object_scale("grill")
        return p

    def grill_yaw(self) -> torch.Tensor:
        q = self.grill.pose.q
        return 2 * torch.atan2(q[:, 3], q[:, 0])

    def evaluate(self) -> dict[str, torch.Tensor]:
        s = self.object_scale("grill")
        top = self.grate_center()
        half = (GRILL_HALF[0] * s - 0.02, GRILL_HALF[1] * s - 0.02, ON_GRILL_ABOVE / 2)
        centre = top + torch.tensor([0.0, 0.0, ON_GRILL_ABOVE / 2], device=self.device)
        on = [in_box(m.pose.p, centre, half, self.grill_yaw()) & ~self.agent.is_grasping(m)
              for m in (self.chicken, self.steak)]
        on = torch.stack(on, dim=1)
        named = on.gather(1, self._variation[:, None])[:, 0]
        return dict(success=named, chicken_on_grill=on[:, 0], steak_on_grill=on[:, 1],
                    variation=self._variation.clone())

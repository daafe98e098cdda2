"""GetIceFromFridge-v1 (RLBench / The Colosseum ``get_ice_from_fridge``): pick up the cup and push it against the
fridge's ice dispenser lever.

A mini fridge (a 26 x 34 x 50 cm body with a door, a handle and a dark dispenser niche on the door) stands at the
robot's left, its door facing the workspace. Over the niche a hood overhangs the door by 9 cm; the dispenser's lever
(a 5 x 8 cm plate, the "tongue") hangs from the hood on a revolute joint 3 cm in front of the door and swings back
towards the door (up to 20 degrees) when pushed; gravity swings it back. A cup (a 5.6 cm wide, 9 cm tall cylinder
with a dark opening) stands on the table in front of the fridge.
Randomizations: the fridge's position (its door's centre at x in [-0.05, 0.05], y in [0.30, 0.34]) and yaw
(+-0.2 rad about facing -y); the cup's position in the fridge's frame (14-20 cm in front of the lever, +-5 cm
sideways).
Success (RLBench: the lever's joint moved more than 1 degree and the cup is detected by the sensor under the
dispenser): the lever is turned more than 1 degree and the cup's centre is under the dispenser (within 3.5 cm of
its centre line sideways, between the door and 7 cm in front of the lever, below the hood and above 6 cm).
Deviations from RLBench: the fridge is a box-built mini fridge standing on the table (RLBench's is a full-size model
beside the table) and its yaw range is +-0.2 rad (RLBench: +-45 degrees); the cup is a plain cylinder.
"""
from __future__ import annotations

import numpy as np
import sapien.physx as physx
import torch

from mani_skill.utils.registration import register_env

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import (ColosseumEnv, add_box, add_cylinder, build_dynamic, build_hinged, in_box,
                                  material, place, rotate_z)

# Fridge frame: origin on the table under the door's centre, +x out of the door (towards the workspace), z up.
BODY_DEPTH, BODY_HALF_WIDTH, BODY_HEIGHT, DOOR = 0.26, 0.17, 0.50, 0.02
HOOD_FRONT, HOOD_BOTTOM, HOOD_TOP, HOOD_HALF_WIDTH = 0.09, 0.25, 0.30, 0.07
NICHE_BOTTOM = 0.06  # the niche's (and the detector's) lower edge
LEVER_X, LEVER_LENGTH, LEVER_HALF_WIDTH, LEVER_HALF_THICK = 0.03, 0.08, 0.025, 0.003
LEVER_LIMIT = np.deg2rad(20.0)
PRESSED_ABOVE = np.deg2rad(1.0)
DETECT_HALF_WIDTH, DETECT_FRONT = 0.035, 0.07  # sideways, and in front of the lever
CUP_RADIUS, CUP_HEIGHT = 0.028, 0.09
CUP_FRICTION = physx.PhysxMaterial(0.9, 0.9, 0.0)
FRIDGE_X, FRIDGE_Y, FRIDGE_YAW = (-0.05, 0.05), (0.30, 0.34), (-0.2, 0.2)
FACING = -np.pi / 2  # the fridge frame's +x along world -y
CUP_AHEAD, CUP_SIDE = (0.14, 0.20), (-0.05, 0.05)


def _body(link, scale: float) -> None:
    white, door, dark = material((0.92, 0.92, 0.9), 0.4), material((0.85, 0.86, 0.86), 0.3, 0.2), material((0.1, 0.1, 0.12), 0.4)
    steel = material((0.6, 0.6, 0.62), 0.3, 0.8)
    add_box(link, (-BODY_DEPTH / 2 - DOOR, 0, BODY_HEIGHT / 2), (BODY_DEPTH / 2, BODY_HALF_WIDTH, BODY_HEIGHT / 2), white,
            scale)
    add_box(link, (-DOOR / 2, 0, BODY_HEIGHT / 2 + 0.005), (DOOR / 2, BODY_HALF_WIDTH, BODY_HEIGHT / 2 - 0.005), door,
            scale)
    add_box(link, (0.001, 0, (NICHE_BOTTOM + HOOD_BOTTOM) / 2), (0.001, HOOD_HALF_WIDTH, (HOOD_BOTTOM - NICHE_BOTTOM) / 2),
            dark, scale, collision=False)  # the dispenser niche
    add_box(link, (HOOD_FRONT / 2, 0, (HOOD_BOTTOM + HOOD_TOP) / 2),
            (HOOD_FRONT / 2, HOOD_HALF_WIDTH, (HOOD_TOP - HOOD_BOTTOM) / 2), dark, scale)
    add_box(link, (0.03, 0, NICHE_BOTTOM - 0.005), (0.03, HOOD_HALF_WIDTH, 0.005), steel, scale)  # the drip tray
    add_box(link, (0.015, -BODY_HALF_WIDTH + 0.03, 0.40), (0.008, 0.008, 0.06), steel, scale)  # the door handle


def _lever(link, scale: float) -> None:
    # The lever frame is at the hinge; its plate hangs straight down (the hinge's "lid" axis -x is unused).
    add_box(link, (0, 0, -LEVER_LENGTH / 2), (LEVER_HALF_THICK, LEVER_HALF_WIDTH, LEVER_LENGTH / 2),
            material((0.55, 0.56, 0.6), 0.3, 0.6), scale)


def _cup(builder, scale: float) -> None:
    add_cylinder(builder, (0, 0, 0), CUP_RADIUS, CUP_HEIGHT / 2, material((0.2, 0.45, 0.8), 0.4), scale,
                 physical=CUP_FRICTION, density=300.0)
    add_cylinder(builder, (0, 0, CUP_HEIGHT / 2), CUP_RADIUS - 0.004, 0.001, material((0.05, 0.05, 0.07), 0.6), scale,
                 collision=False)  # the opening


@register_env("GetIceFromFridge-v1", max_episode_steps=300)
class GetIceFromFridgeEnv(ColosseumEnv):
    INSTRUCTION = "get ice from fridge"

    def _load_task_objects(self, options: dict) -> None:
        s = self.object_scale("fridge")
        # build_hinged turns the lever about the body's y axis; a positive angle swings its lower edge towards the
        # door (-x), as a pushed dispenser lever swings.
        self.fridge = build_hinged(self.scene, "fridge", lambda link: _body(link, s), lambda link: _lever(link, s),
                                   (LEVER_X, 0.0, HOOD_BOTTOM), float(LEVER_LIMIT), s, damping=0.05, friction=0.0)
        c = self.object_scale("cup")
        self.cup = build_dynamic(self.scene, "cup", lambda b: _cup(b, c), (0.0, 0.1, CUP_HEIGHT / 2 * c))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        xyz = self.uniform_position(env_idx, FRIDGE_X, FRIDGE_Y)
        yaw = FACING + self.uniform(env_idx, *FRIDGE_YAW)
        place(self.fridge, xyz, yaw_quaternion(yaw))
        self.fridge.set_qpos(torch.zeros(b, 1, device=self.device))
        local = torch.stack([LEVER_X * self.object_scale("fridge") + self.uniform(env_idx, *CUP_AHEAD),
                             self.uniform(env_idx, *CUP_SIDE)], dim=1)
        cup = torch.zeros(b, 3, device=self.device)
        cup[:, :2] = xyz[:, :2] + rotate_z(local, yaw)
        cup[:, 2] = CUP_HEIGHT / 2 * self.object_scale("cup")
        place(self.cup, cup)

    def lever_angle(self) -> torch.Tensor:
        """(num_envs,) the lever's joint angle in radians (0 = hanging free)."""
        return self.fridge.get_qpos()[:, 0]

    def fridge_frame(self) -> tuple[torch.Tensor, torch.Tensor]:
        """((num_envs, 3) world position, (num_envs,) yaw) of the fridge frame (one pose read: they are slow)."""
        pose = self.fridge.pose
        return pose.p, 2 * torch.atan2(pose.q[:, 3], pose.q[:, 0])

    def to_world(self, local: tuple[float, float, float],
                 frame: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
        """(num_envs, 3) world points of fridge-frame ``local`` (unscaled; scaled here by the fridge's size)."""
        p, yaw = self.fridge_frame() if frame is None else frame
        local = torch.tensor(local, device=self.device) * self.object_scale("fridge")
        xy = rotate_z(local[None, :2].expand(len(yaw), 2), yaw)
        return torch.cat([p[:, :2] + xy, p[:, 2:] + local[2]], dim=1)

    def lever_hinge(self) -> torch.Tensor:
        """(num_envs, 3) world position of the lever's hinge."""
        return self.to_world((LEVER_X, 0.0, HOOD_BOTTOM))

    def evaluate(self) -> dict[str, torch.Tensor]:
        s = self.object_scale("fridge")
        frame = self.fridge_frame()
        # The detector: between the door and DETECT_FRONT in front of the lever, below the hood, above the tray.
        x0, x1 = 0.0, LEVER_X + DETECT_FRONT
        centre = self.to_world(((x0 + x1) / 2, 0.0, (NICHE_BOTTOM + HOOD_BOTTOM) / 2), frame)
        half = (s * (x1 - x0) / 2, s * DETECT_HALF_WIDTH, s * (HOOD_BOTTOM - NICHE_BOTTOM) / 2)
        detected = in_box(self.cup.pose.p, centre, half, frame[1])
        pressed = self.lever_angle() > PRESSED_ABOVE
        return dict(success=detected & pressed, cup_detected=detected, lever_pressed=pressed,
                    variation=self._variation.clone())

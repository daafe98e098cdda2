"""CloseBox-v1 (RLBench / The Colosseum ``close_box``): close the box's lid.

An open-topped box (bottom and four walls, 16 x 22 x 9 cm) with a lid hinged along its far top edge; the lid
starts open past vertical (115 degrees), resting on its hinge's limit.
Randomizations: the box's position (x in [-0.1, -0.02], y in [-0.12, 0.12]) and yaw (+-0.35 rad).
Success (RLBench's joint condition on the lid): the lid's hinge angle is below 0.1 rad (about 6 degrees).
"""
from __future__ import annotations

import numpy as np
import torch

from mani_skill.utils.registration import register_env

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import ColosseumEnv, add_box, build_hinged, material, place, rotate_z

DEPTH, WIDTH, HEIGHT, WALL = 0.16, 0.22, 0.09, 0.008


def _body(link, scale: float) -> None:
    mat = material((0.55, 0.35, 0.2), 0.7)
    add_box(link, (0, 0, WALL / 2), (DEPTH / 2, WIDTH / 2, WALL / 2), mat, scale)
    for sx in (-1, 1):
        add_box(link, (sx * (DEPTH / 2 - WALL / 2), 0, HEIGHT / 2), (WALL / 2, WIDTH / 2, HEIGHT / 2), mat, scale)
    for sy in (-1, 1):
        add_box(link, (0, sy * (WIDTH / 2 - WALL / 2), HEIGHT / 2), (DEPTH / 2, WALL / 2, HEIGHT / 2), mat, scale)


def _lid(link, scale: float) -> None:
    add_box(link, (-DEPTH / 2, 0, WALL / 2), (DEPTH / 2, WIDTH / 2, WALL / 2), material((0.7, 0.48, 0.28), 0.6), scale)


@register_env("CloseBox-v1", max_episode_steps=300)
class CloseBoxEnv(ColosseumEnv):
    INSTRUCTION = "close box"
    NAME = "box"  # the articulation's scene name (and its Colosseum config's manipulated object)
    HINGE = (DEPTH / 2, 0.0, HEIGHT)  # body frame: the far top edge
    LID_LENGTH = DEPTH
    OPEN_ANGLE = float(np.deg2rad(115.0))
    CLOSED_BELOW = 0.1
    X_RANGE, Y_RANGE, YAW_RANGE = (-0.1, -0.02), (-0.12, 0.12), (-0.35, 0.35)

    def _build(self, scale: float):
        return build_hinged(self.scene, self.NAME, lambda link: _body(link, scale), lambda link: _lid(link, scale),
                            self.HINGE, self.OPEN_ANGLE, scale)

    def _load_task_objects(self, options: dict) -> None:
        self.hinged = self._build(self.object_scale(self.NAME))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        xyz = self.uniform_position(env_idx, self.X_RANGE, self.Y_RANGE)
        place(self.hinged, xyz, yaw_quaternion(self.uniform(env_idx, *self.YAW_RANGE)))
        self.hinged.set_qpos(torch.full((b, 1), self.OPEN_ANGLE, device=self.device))

    def lid_angle(self) -> torch.Tensor:
        """(num_envs,) hinge angle in radians (0 = shut)."""
        return self.hinged.get_qpos()[:, 0]

    def hinge_frame(self) -> tuple[torch.Tensor, torch.Tensor, float]:
        """(world hinge point (num_envs, 3), the body's yaw (num_envs,), the lid's length) for this episode."""
        scale = self.object_scale(self.NAME)
        root = self.hinged.pose
        yaw = 2 * torch.atan2(root.q[:, 3], root.q[:, 0])
        hinge = torch.tensor(self.HINGE, device=self.device) * scale
        offset = rotate_z(hinge[None, :2].expand(len(yaw), 2), yaw)
        point = torch.cat([root.p[:, :2] + offset, root.p[:, 2:] + hinge[2]], dim=1)
        return point, yaw, self.LID_LENGTH * scale

    def evaluate(self) -> dict[str, torch.Tensor]:
        angle = self.lid_angle()
        return dict(success=angle < self.CLOSED_BELOW, lid_angle=angle, variation=self._variation.clone())

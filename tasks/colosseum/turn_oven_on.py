"""TurnOvenOn-v1 (RLBench / The Colosseum ``turn_oven_on``): turn the oven's knob to on.

An oven (a 36 x 30 x 24 cm body with a door facing the robot and two knobs on the top panel, near the front edge)
stands in front of it. The right knob is on a vertical revolute joint (with friction, so it stays where it is
turned) and has a grip bar across its top; the left knob is the timer, fixed.
Randomizations: the oven's position (front face at x in [0.08, 0.13], y in [-0.06, 0.06]).
Success (RLBench's joint condition on the knob): the knob is turned more than 60 degrees.
"""
from __future__ import annotations

import numpy as np
import sapien
import torch

from mani_skill.utils.registration import register_env

from tasks.colosseum.base import ColosseumEnv, add_box, add_cylinder, add_link, material, place

BODY_HALF = (0.15, 0.18, 0.12)  # depth (x), width (y), height (z) halves; the front face is the body frame's x = 0
KNOB_X, KNOB_Y = 0.05, -0.09  # the on knob's axis on the top panel (body frame)
KNOB_RADIUS, KNOB_HALF_LENGTH = 0.022, 0.01
BAR_HALF = (0.006, 0.02, 0.012)  # the grip bar on the knob's top (lies along y when off)
TURN_LIMIT = np.deg2rad(100.0)
ON_ABOVE = np.deg2rad(60.0)
FRONT_X, OVEN_Y = (0.08, 0.13), (-0.06, 0.06)


def _body(link, scale: float) -> None:
    body, dark, steel = material((0.85, 0.85, 0.83), 0.4, 0.3), material((0.08, 0.08, 0.08), 0.2), material((0.6, 0.6, 0.62), 0.3, 0.8)
    h = BODY_HALF
    add_box(link, (h[0], 0, h[2]), h, body, scale)
    add_box(link, (-0.002, 0, 0.10), (0.002, h[1] - 0.03, 0.07), dark, scale, collision=False)  # door window
    add_box(link, (-0.012, 0, 0.195), (0.012, 0.12, 0.008), steel, scale)  # door handle
    add_cylinder(link, (KNOB_X, -KNOB_Y, 2 * h[2] + KNOB_HALF_LENGTH), KNOB_RADIUS, KNOB_HALF_LENGTH, dark,
                 scale)  # the timer knob (fixed)


def _knob(link, scale: float) -> None:
    dark = material((0.08, 0.08, 0.08), 0.3)
    add_cylinder(link, (0, 0, KNOB_HALF_LENGTH), KNOB_RADIUS, KNOB_HALF_LENGTH, dark, scale)
    add_box(link, (0, 0, 2 * KNOB_HALF_LENGTH + BAR_HALF[2]), BAR_HALF, material((0.7, 0.7, 0.72), 0.3, 0.6), scale)


def build_oven(scene, scale: float):
    builder = scene.create_articulation_builder()
    body = add_link(builder, "oven_body", lambda link: _body(link, scale))
    knob = add_link(builder, "oven_knob", lambda link: _knob(link, scale), parent=body)
    knob.set_joint_name("knob_joint")
    # A revolute joint turns about its frame's x axis, here turned to the body's +z: a positive angle turns the
    # knob counter-clockwise seen from above.
    up = [0.7071068, 0.0, -0.7071068, 0.0]
    knob.set_joint_properties(type="revolute", limits=[[0.0, TURN_LIMIT]],
                              pose_in_parent=sapien.Pose([KNOB_X * scale, KNOB_Y * scale, 2 * BODY_HALF[2] * scale], up),
                              pose_in_child=sapien.Pose(q=up), friction=0.0, damping=0.5)
    builder.initial_pose = sapien.Pose([0.12, 0.0, 0.0])
    oven = builder.build(name="oven", fix_root_link=True)
    oven.joints_map["knob_joint"].set_friction(0.2)
    return oven


@register_env("TurnOvenOn-v1", max_episode_steps=300)
class TurnOvenOnEnv(ColosseumEnv):
    INSTRUCTION = "turn on the oven"

    def _load_task_objects(self, options: dict) -> None:
        self.oven = build_oven(self.scene, self.object_scale("oven"))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        xyz = self.uniform_position(env_idx, FRONT_X, OVEN_Y)
        place(self.oven, xyz)
        self.oven.set_qpos(torch.zeros(b, 1, device=self.device))

    def knob_angle(self) -> torch.Tensor:
        """(num_envs,) the knob's turn in radians (0 = off)."""
        return self.oven.get_qpos()[:, 0]

    def knob_grip(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the knob's grip bar (with the knob off)."""
        scale = self.object_scale("oven")
        p = self.oven.pose.p.clone()
        p[:, 0] += KNOB_X * scale
        p[:, 1] += KNOB_Y * scale
        p[:, 2] += (2 * BODY_HALF[2] + 2 * KNOB_HALF_LENGTH + BAR_HALF[2]) * scale
        return p

    def evaluate(self) -> dict[str, torch.Tensor]:
        angle = self.knob_angle()
        return dict(success=angle > ON_ABOVE, knob_angle=angle, variation=self._variation.clone())

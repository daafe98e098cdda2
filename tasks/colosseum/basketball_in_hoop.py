"""BasketballInHoop-v1 (RLBench / The Colosseum ``basketball_in_hoop``): put the ball through the hoop.

A hoop (a post, a backboard and a horizontal ring of 7 cm inner radius 26 cm above the table, all static) stands
in front of the robot; a 3 cm ball lies on the table at its left.
Randomizations: the hoop's position (x in [0.06, 0.12], y in [-0.14, -0.04]); the ball's (x in [-0.08, 0.04],
y in [0.10, 0.22]).
Success (RLBench: the ball is detected inside the hoop's net), latched at every physics step: the ball's centre
has passed inside the ring's cylinder, from the rim down to 6 cm below it.
"""
from __future__ import annotations

import sapien.physx as physx
import torch

from mani_skill.utils.registration import register_env

from tasks.colosseum.base import (ColosseumEnv, add_box, build_dynamic, build_fixture, material, place,
                                  ring_of_boxes)

BALL_RADIUS = 0.03
RING_HEIGHT, RING_RADIUS, RING_TUBE = 0.26, 0.078, 0.006  # ring centre height, mean radius, half thickness
RING_REACH = 0.13  # ring centre in front of the post (towards the robot, -x)
HOOP_X, HOOP_Y = (0.06, 0.12), (-0.14, -0.04)
BALL_X, BALL_Y = (-0.08, 0.04), (0.10, 0.22)
NET_DEPTH = 0.06
RUBBER = physx.PhysxMaterial(1.0, 1.0, 0.0)  # static and dynamic friction of rubber; restitution 0


def _hoop_parts(builder, scale: float) -> None:
    post, board, rim = material((0.3, 0.3, 0.32), 0.4, 0.6), material((0.95, 0.95, 0.95), 0.5), material((0.9, 0.3, 0.05), 0.4)
    top = RING_HEIGHT + 0.12
    add_box(builder, (RING_REACH, 0, top / 2), (0.012, 0.012, top / 2), post, scale)
    add_box(builder, (RING_REACH - 0.02, 0, RING_HEIGHT + 0.06), (0.006, 0.13, 0.09), board, scale)
    add_box(builder, (RING_REACH / 2 + 0.02, 0, RING_HEIGHT), (RING_REACH / 2 - 0.03 - RING_RADIUS / 2, 0.01, 0.005),
            post, scale)  # the bracket from the board to the ring
    add_box(builder, (RING_REACH, 0, 0.005), (0.06, 0.06, 0.005), post, scale)  # foot
    ring_of_boxes(builder, (0, 0, RING_HEIGHT), RING_RADIUS, RING_TUBE, 16, rim, scale)


@register_env("BasketballInHoop-v1", max_episode_steps=300)
class BasketballInHoopEnv(ColosseumEnv):
    INSTRUCTION = "put the ball in the hoop"
    SUBGOALS = ("through_hoop",)

    def _load_task_objects(self, options: dict) -> None:
        s = self.object_scale("hoop")
        # The actor's origin is under the ring's centre.
        self.hoop = build_fixture(self.scene, "hoop", lambda b: _hoop_parts(b, s), (0.13, -0.09, 0.0))
        r = BALL_RADIUS * self.object_scale("ball")

        def ball(builder) -> None:
            builder.add_sphere_collision(radius=r, material=RUBBER)
            builder.add_sphere_visual(radius=r, material=material((0.95, 0.45, 0.1), 0.7))

        self.ball = build_dynamic(self.scene, "ball", ball, (0.0, 0.15, r))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        hoop = self.uniform_position(env_idx, HOOP_X, HOOP_Y)
        place(self.hoop, hoop)
        ball = self.uniform_position(env_idx, BALL_X, BALL_Y, BALL_RADIUS * self.object_scale("ball"))
        place(self.ball, ball)

    def ring_center(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the ring."""
        p = self.hoop.pose.p.clone()
        p[:, 2] += RING_HEIGHT * self.object_scale("hoop")
        return p

    def inner_radius(self) -> float:
        return (RING_RADIUS - RING_TUBE) * self.object_scale("hoop")

    def _subgoal_conditions(self) -> dict[str, torch.Tensor]:
        d = self.ball.pose.p - self.ring_center()
        inside = torch.linalg.norm(d[:, :2], dim=1) < self.inner_radius()
        return dict(through_hoop=inside & (d[:, 2] < 0.0) & (d[:, 2] > -NET_DEPTH))

    def evaluate(self) -> dict[str, torch.Tensor]:
        latched = self.latched_subgoals()
        return dict(**latched, success=latched["through_hoop"], variation=self._variation.clone())

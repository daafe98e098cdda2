"""Hockey-v1 (RLBench / The Colosseum ``hockey``): hit the ball into the net with the hockey stick.

A 24 cm stick lies along y at the robot's right; a 4.4 cm ball lies in front of the robot and a goal (a 20 cm
wide mouth facing the robot, 10 cm deep, with 4 cm tall side and back walls) stands 15 cm beyond it.
Randomizations: the stick's position (x in [-0.14, -0.10], y in [-0.26, -0.20]); the ball's (x in [-0.06, -0.02],
y in [-0.05, 0.05]); the goal's sideways offset from the ball (+-4 cm).
Success (RLBench: the ball is detected in the net): the ball's centre is inside the goal, behind its mouth.
"""
from __future__ import annotations

import sapien
import sapien.physx as physx
import torch

from mani_skill.utils.building import actors
from mani_skill.utils.registration import register_env

from tasks.colosseum.base import ColosseumEnv, add_box, build_dynamic, build_fixture, in_box, material, place

STICK_HALF = (0.012, 0.12, 0.012)
BALL_RADIUS = 0.022
MOUTH_HALF, GOAL_DEPTH, WALL_HEIGHT, WALL = 0.10, 0.10, 0.04, 0.008
GOAL_AHEAD, GOAL_SHIFT = 0.15, (-0.04, 0.04)
STICK_X, STICK_Y = (-0.14, -0.10), (-0.26, -0.20)
BALL_X, BALL_Y = (-0.06, -0.02), (-0.05, 0.05)
ROLLING = physx.PhysxMaterial(0.6, 0.6, 0.0)


def _goal_parts(builder, scale: float) -> None:
    """The goal's frame: origin on the table at the middle of its mouth; the net extends along +x."""
    net = material((0.9, 0.9, 0.9), 0.6)
    h = WALL_HEIGHT / 2
    add_box(builder, (GOAL_DEPTH + WALL / 2, 0, h), (WALL / 2, MOUTH_HALF + WALL, h), net, scale)
    for sy in (-1, 1):
        add_box(builder, (GOAL_DEPTH / 2, sy * (MOUTH_HALF + WALL / 2), h), (GOAL_DEPTH / 2 + WALL / 2, WALL / 2, h),
                material((0.8, 0.1, 0.1), 0.5), scale)


@register_env("Hockey-v1", max_episode_steps=400)
class HockeyEnv(ColosseumEnv):
    INSTRUCTION = "hit the ball into the net"

    def _load_task_objects(self, options: dict) -> None:
        s = self.object_scale("stick")
        self.stick = actors.build_box(self.scene, half_sizes=[h * s for h in STICK_HALF], color=[0.15, 0.15, 0.5, 1.0],
                                      name="stick", initial_pose=sapien.Pose([-0.12, -0.23, STICK_HALF[2] * s]))
        r = BALL_RADIUS * self.object_scale("ball")

        def ball(builder) -> None:
            builder.add_sphere_collision(radius=r, material=ROLLING)
            builder.add_sphere_visual(radius=r, material=material((0.95, 0.85, 0.1), 0.5))

        self.ball = build_dynamic(self.scene, "ball", ball, (-0.04, 0.0, r))
        self.goal = build_fixture(self.scene, "goal", lambda b: _goal_parts(b, self.object_scale("goal")),
                                 (0.11, 0.0, 0.0))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        stick = self.uniform_position(env_idx, STICK_X, STICK_Y, STICK_HALF[2] * self.object_scale("stick"))
        place(self.stick, stick)
        ball = self.uniform_position(env_idx, BALL_X, BALL_Y, BALL_RADIUS * self.object_scale("ball"))
        place(self.ball, ball)
        goal = ball.clone()
        goal[:, 0] += GOAL_AHEAD
        goal[:, 1] += self.uniform(env_idx, *GOAL_SHIFT)
        goal[:, 2] = 0.0
        place(self.goal, goal)

    def net_center(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the space inside the goal, on the table."""
        p = self.goal.pose.p.clone()
        p[:, 0] += GOAL_DEPTH / 2 * self.object_scale("goal")
        return p

    def evaluate(self) -> dict[str, torch.Tensor]:
        s = self.object_scale("goal")
        inside = in_box(self.ball.pose.p, self.net_center(), (GOAL_DEPTH / 2 * s, MOUTH_HALF * s, 0.1))
        return dict(success=inside, variation=self._variation.clone())

"""PlaceWineAtRackLocation-v1 (RLBench / The Colosseum ``place_wine_at_rack_location``): put the wine bottle in the
named compartment of the rack.

A wine bottle (a 6 cm wide, 20 cm tall body with an 8 cm neck) stands on the table near the robot; a wooden rack of
three upright compartments side by side (10 cm square inside, 10 cm tall walls on a base) stands beyond it. Unlike
RLBench's rack, which holds the bottle lying down, this one holds it standing (see docs/tasks.md).
Randomizations: the bottle's position (x in [-0.12, -0.06], y in [0.0, 0.15]); the rack's (x in [0.08, 0.12],
y in [-0.06, 0.0]).
Variations: the compartment, as the robot sees it (left, middle, right).
Success (RLBench: the bottle is detected in the rack's slot): the bottle's centre is over the named compartment
(within 3 cm of its centre), the bottle stands upright (tilt under 0.3 rad) on the rack's base and is not grasped.
"""
from __future__ import annotations

import sapien.physx as physx
import torch

from mani_skill.utils.registration import register_env

from tasks.colosseum.base import ColosseumEnv, add_box, add_cylinder, build_dynamic, build_fixture, material, place

BODY_RADIUS, BODY_HALF = 0.03, 0.10
NECK_RADIUS, NECK_HALF = 0.012, 0.04
CELL, WALL, WALL_HEIGHT, BASE = 0.10, 0.01, 0.10, 0.01  # inner width, wall thickness, wall height, base thickness
BOTTLE_X, BOTTLE_Y = (-0.12, -0.06), (0.0, 0.15)
RACK_X, RACK_Y = (0.08, 0.12), (-0.06, 0.0)
IN_CELL_XY, UPRIGHT_TILT = 0.03, 0.3
BOTTLE_DENSITY = 500.0  # kg/m^3 over the solid shape: 0.3 kg, a part-full bottle
GRIPPY = physx.PhysxMaterial(0.9, 0.9, 0.0)  # a label's friction, so the grasp holds the standing bottle


def _bottle_parts(builder, scale: float) -> None:
    glass, cap = material((0.1, 0.3, 0.12), 0.2), material((0.5, 0.05, 0.1), 0.5)
    add_cylinder(builder, (0, 0, 0), BODY_RADIUS, BODY_HALF, glass, scale, physical=GRIPPY, density=BOTTLE_DENSITY)
    add_cylinder(builder, (0, 0, BODY_HALF + NECK_HALF), NECK_RADIUS, NECK_HALF, glass, scale, physical=GRIPPY,
                 density=BOTTLE_DENSITY)
    add_cylinder(builder, (0, 0, BODY_HALF + 2 * NECK_HALF - 0.01), NECK_RADIUS + 0.002, 0.01, cap, scale,
                 collision=False)


def _rack_parts(builder, scale: float) -> None:
    """Compartments side by side along y; the origin is on the table under the middle one's centre."""
    wood = material((0.55, 0.38, 0.22), 0.8)
    pitch = CELL + WALL
    add_box(builder, (0, 0, BASE / 2), (pitch / 2 + WALL / 2, 1.5 * pitch + WALL / 2, BASE / 2), wood, scale)
    for k in range(4):  # walls between and beside the compartments (along x)
        add_box(builder, (0, (k - 1.5) * pitch, BASE + WALL_HEIGHT / 2), (pitch / 2 + WALL / 2, WALL / 2, WALL_HEIGHT / 2),
                wood, scale)
    for sx in (-1, 1):  # front and back walls (along y)
        add_box(builder, (sx * pitch / 2, 0, BASE + WALL_HEIGHT / 2), (WALL / 2, 1.5 * pitch + WALL / 2, WALL_HEIGHT / 2),
                wood, scale)


@register_env("PlaceWineAtRackLocation-v1", max_episode_steps=400)
class PlaceWineAtRackLocationEnv(ColosseumEnv):
    VARIATION_NAMES = ("left", "middle", "right")
    INSTRUCTION = "stack the wine bottle to the {} of the rack"

    def _load_task_objects(self, options: dict) -> None:
        s = self.object_scale("bottle")
        self.bottle = build_dynamic(self.scene, "bottle", lambda b: _bottle_parts(b, s), (0.0, 0.18, BODY_HALF * s))
        self.rack = build_fixture(self.scene, "rack", lambda b: _rack_parts(b, self.object_scale("rack")),
                                 (0.07, -0.11, 0.0))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        bottle = self.uniform_position(env_idx, BOTTLE_X, BOTTLE_Y, BODY_HALF * self.object_scale("bottle"))
        place(self.bottle, bottle)
        rack = self.uniform_position(env_idx, RACK_X, RACK_Y)
        place(self.rack, rack)

    def cell_center(self) -> torch.Tensor:
        """(num_envs, 3) world centre of the named compartment's floor (left is +y, as the robot sees it)."""
        s = self.object_scale("rack")
        p = self.rack.pose.p.clone()
        p[:, 1] += (1 - self._variation).float() * (CELL + WALL) * s
        p[:, 2] += BASE * s
        return p

    def evaluate(self) -> dict[str, torch.Tensor]:
        p = self.bottle.pose.p
        cell = self.cell_center()
        axis = self.bottle.pose.to_transformation_matrix()[:, :3, 2]
        upright = torch.acos(axis[:, 2].clamp(-1.0, 1.0)) < UPRIGHT_TILT
        on_base = p[:, 2] - BODY_HALF * self.object_scale("bottle") < cell[:, 2] + 0.02
        inside = torch.linalg.norm(p[:, :2] - cell[:, :2], dim=1) < IN_CELL_XY
        return dict(success=inside & upright & on_base & ~self.agent.is_grasping(self.bottle),
                    variation=self._variation.clone())

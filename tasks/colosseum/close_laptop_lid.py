"""CloseLaptopLid-v1 (RLBench / The Colosseum ``close_laptop_lid``): close the laptop's lid.

A laptop: a 26 x 34 x 2 cm base with a keyboard and a 22 cm screen lid hinged along its far edge, open at 105
degrees (leaning back past vertical, resting on its hinge's limit).
Randomizations: the laptop's position (x in [-0.15, -0.08], y in [-0.1, 0.1]) and yaw (+-0.3 rad).
Success (RLBench's joint condition on the lid): the lid's hinge angle is below 0.1 rad (about 6 degrees).
"""
from __future__ import annotations

import numpy as np

from mani_skill.utils.registration import register_env

from tasks.colosseum.base import add_box, build_hinged, material
from tasks.colosseum.close_box import CloseBoxEnv

BASE_DEPTH, BASE_WIDTH, BASE_THICK = 0.26, 0.34, 0.02
LID_DEPTH, LID_THICK = 0.22, 0.01


def _base(link, scale: float) -> None:
    add_box(link, (0, 0, BASE_THICK / 2), (BASE_DEPTH / 2, BASE_WIDTH / 2, BASE_THICK / 2),
            material((0.6, 0.6, 0.62), 0.4, 0.5), scale)
    add_box(link, (-0.01, 0, BASE_THICK + 0.0005), (0.08, 0.14, 0.0005), material((0.1, 0.1, 0.1), 0.8), scale,
            collision=False)  # keyboard


def _screen(link, scale: float) -> None:
    add_box(link, (-LID_DEPTH / 2, 0, LID_THICK / 2), (LID_DEPTH / 2, BASE_WIDTH / 2 - 0.005, LID_THICK / 2),
            material((0.6, 0.6, 0.62), 0.4, 0.5), scale)
    add_box(link, (-LID_DEPTH / 2, 0, -0.0005), (LID_DEPTH / 2 - 0.015, BASE_WIDTH / 2 - 0.02, 0.0005),
            material((0.05, 0.08, 0.15), 0.2), scale, collision=False)  # the display, on the lid's inner face


@register_env("CloseLaptopLid-v1", max_episode_steps=300)
class CloseLaptopLidEnv(CloseBoxEnv):
    INSTRUCTION = "close laptop lid"
    NAME = "laptop"
    HINGE = (BASE_DEPTH / 2 - 0.01, 0.0, BASE_THICK)
    LID_LENGTH = LID_DEPTH
    OPEN_ANGLE = float(np.deg2rad(105.0))
    X_RANGE, Y_RANGE, YAW_RANGE = (-0.15, -0.08), (-0.1, 0.1), (-0.3, 0.3)

    def _build(self, scale: float):
        return build_hinged(self.scene, self.NAME, lambda link: _base(link, scale), lambda link: _screen(link, scale),
                            self.HINGE, self.OPEN_ANGLE, scale)

"""OpenDrawer-v1 (RLBench / The Colosseum ``open_drawer``): open the named drawer of a three-drawer cabinet.

The cabinet (three prismatic drawers with bar handles, built from boxes) stands at the robot's left, its drawers
opening towards the robot's side (-y).
Randomizations: the cabinet's position (x in [-0.03, 0.05], its front y in [0.33, 0.37]); all drawers start shut.
Variations: which drawer to open (bottom, middle, top).
Success (RLBench's joint condition on the drawer): the named drawer is open more than 15 cm.
"""
from __future__ import annotations

import torch

from mani_skill.utils.registration import register_env

from tasks.colosseum.base import ColosseumEnv, place
from tasks.memorybench.reopen_drawer import CABINET_YAW_Q, HANDLE_STANDOFF, NUM_DRAWERS, build_cabinet, drawer_center_z

X_RANGE = (-0.03, 0.05)
FRONT_Y_RANGE = (0.33, 0.37)
OPENED_ABOVE = 0.15


@register_env("OpenDrawer-v1", max_episode_steps=400)
class OpenDrawerEnv(ColosseumEnv):
    VARIATION_NAMES = ("bottom", "middle", "top")
    INSTRUCTION = "open the {} drawer"

    def _load_task_objects(self, options: dict) -> None:
        self.cabinet = build_cabinet(self.scene, scale=self.object_scale("cabinet"))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        xyz = torch.zeros(b, 3, device=self.device)
        xyz[:, 0] = self.uniform(env_idx, *X_RANGE)
        xyz[:, 1] = self.uniform(env_idx, *FRONT_Y_RANGE)
        place(self.cabinet, xyz, torch.tensor(CABINET_YAW_Q, device=self.device).expand(b, 4))
        self.cabinet.set_qpos(torch.zeros(b, NUM_DRAWERS, device=self.device))

    def drawer_qpos(self) -> torch.Tensor:
        """(num_envs, 3) opening of each drawer in metres (0 = shut)."""
        return self.cabinet.get_qpos()

    def handle_position(self) -> torch.Tensor:
        """(num_envs, 3) world position of the centre of the named drawer's handle bar, as it is now."""
        k = self._variation
        scale = self.object_scale("cabinet")
        q = self.drawer_qpos().gather(1, k[:, None])[:, 0]
        root = self.cabinet.pose.p
        z = torch.tensor([drawer_center_z(i, scale) for i in range(NUM_DRAWERS)], device=self.device)
        return torch.stack([root[:, 0], root[:, 1] - HANDLE_STANDOFF * scale - q, z[k]], dim=1)

    def evaluate(self) -> dict[str, torch.Tensor]:
        opening = self.drawer_qpos().gather(1, self._variation[:, None])[:, 0]
        return dict(success=opening > OPENED_ABOVE, opening=opening, variation=self._variation.clone())

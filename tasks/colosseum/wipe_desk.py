"""WipeDesk-v1 (RLBench / The Colosseum ``wipe_desk``): wipe the dirt off the desk with the sponge.

A sponge (a 9 x 5.6 x 3 cm box) lies on the table at the robot's left; 30 dirt spots (flat brown squares 1 cm
across, visual only) are scattered over a 12 x 18 cm patch of the table at its right.
Randomizations: the patch's centre (x in [-0.02, 0.06], y in [-0.13, -0.07]) and yaw (+-0.3 rad), the spots'
places in it (uniform); the sponge's position (x in [-0.10, 0.0], y in [0.09, 0.17]) and yaw (+-0.8 rad).
Wiping (RLBench's sponge sensor, checked after every control step as RLBench's ``step`` checks it): a spot is
wiped off, and hidden under the table, when its centre lies under the sponge's bottom face and that face is within
5 mm of it in height (the sponge touches the desk, or is pressed into it).
Which spots are left is task state: ``get_state_dict`` / ``set_state_dict`` carry it (with the spots' places).
Success (RLBench: no dirt spot is left): every spot is wiped off.
Deviations from RLBench: 30 spots 1 cm across instead of 50 of 5 mm (visible in 128 px cameras); the sensor is a
5 mm deep volume under the whole bottom face.
"""
from __future__ import annotations

import sapien
import sapien.physx as physx
import torch

from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.actor import Actor
from mani_skill.utils.structs.pose import Pose

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import ColosseumEnv, add_box, build_dynamic, material, place, rotate_z

SPONGE_HALF = (0.045, 0.028, 0.015)
SPONGE_DENSITY = 300.0  # kg/m^3: 45 g
SPONGE_X, SPONGE_Y, SPONGE_YAW = (-0.10, 0.0), (0.09, 0.17), (-0.8, 0.8)
DIRT_POINTS = 30
DIRT_HALF = (0.005, 0.005, 0.0005)
DIRT_COLOR = (0.58, 0.29, 0.0)  # RLBench's
PATCH_HALF = (0.06, 0.09)  # the patch the spots lie in: half extents along its own x and y
PATCH_X, PATCH_Y, PATCH_YAW = (-0.02, 0.06), (-0.13, -0.07), (-0.3, 0.3)
SENSE_DEPTH = 0.005  # how far above a spot the sponge's bottom face may be and still wipe it
HIDDEN_Z = -0.5  # wiped spots go here, under the table top
SPONGE_GRIP = physx.PhysxMaterial(0.9, 0.9, 0.0)


@register_env("WipeDesk-v1", max_episode_steps=400)
class WipeDeskEnv(ColosseumEnv):
    INSTRUCTION = "wipe dirt off the desk"

    def _load_task_objects(self, options: dict) -> None:
        s = self.object_scale("sponge")

        def sponge(builder) -> None:
            half = [h * s for h in SPONGE_HALF]
            builder.add_box_collision(half_size=half, material=SPONGE_GRIP, density=SPONGE_DENSITY)
            builder.add_box_visual(half_size=half, material=material((0.95, 0.8, 0.15), 0.9))

        self.sponge = build_dynamic(self.scene, "sponge", sponge, (-0.05, 0.15, SPONGE_HALF[2] * s))
        self.dirt: list[Actor] = []
        for i in range(DIRT_POINTS):  # visual only: the sponge and the robot pass over them
            builder = self.scene.create_actor_builder()
            add_box(builder, (0, 0, 0), DIRT_HALF, material(DIRT_COLOR, 0.9), collision=False)
            builder.initial_pose = sapien.Pose([0.02, -0.11, HIDDEN_Z - 0.01 * i])
            self.dirt.append(builder.build_kinematic(name=f"dirt_{i}"))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        sponge = self.uniform_position(env_idx, SPONGE_X, SPONGE_Y, SPONGE_HALF[2] * self.object_scale("sponge"))
        place(self.sponge, sponge, yaw_quaternion(self.uniform(env_idx, *SPONGE_YAW)))
        if not hasattr(self, "_dirt_xyz"):
            self._dirt_xyz = torch.zeros(self.num_envs, DIRT_POINTS, 3, device=self.device)
            self._dirt_left = torch.zeros(self.num_envs, DIRT_POINTS, dtype=torch.bool, device=self.device)
            self._patch = torch.zeros(self.num_envs, 3, device=self.device)  # centre x, y and yaw
        patch = torch.stack([self.uniform(env_idx, *PATCH_X), self.uniform(env_idx, *PATCH_Y),
                             self.uniform(env_idx, *PATCH_YAW)], dim=1)
        local = torch.stack([torch.stack([self.uniform(env_idx, -PATCH_HALF[0], PATCH_HALF[0]),
                                          self.uniform(env_idx, -PATCH_HALF[1], PATCH_HALF[1])], dim=1)
                             for _ in range(DIRT_POINTS)], dim=1)  # (b, N, 2)
        xy = patch[:, None, :2] + rotate_z(local.reshape(-1, 2), patch[:, 2].repeat_interleave(DIRT_POINTS)
                                           ).reshape(b, DIRT_POINTS, 2)
        self._patch[env_idx] = patch
        self._dirt_xyz[env_idx] = torch.cat([xy, torch.full((b, DIRT_POINTS, 1), DIRT_HALF[2], device=self.device)], 2)
        self._dirt_left[env_idx] = True
        self._show_dirt()

    # ------------------------------------------------------------------ the sponge sensor
    def _after_control_step(self) -> None:
        super()._after_control_step()
        if not hasattr(self, "_dirt_left"):  # before the first episode
            return
        wiped = self._under_sponge() & self._dirt_left
        if wiped.any():
            self._dirt_left &= ~wiped
            self._show_dirt()

    def _under_sponge(self) -> torch.Tensor:
        """(num_envs, N) bool: spots whose centre is under the sponge's bottom face, at most SENSE_DEPTH below it."""
        pose = self.sponge.pose
        rotation = pose.to_transformation_matrix()[:, :3, :3]
        local = torch.einsum("bnk,bkj->bnj", self._dirt_xyz - pose.p[:, None], rotation)  # sponge frame
        half = torch.tensor(SPONGE_HALF, device=self.device) * self.object_scale("sponge")
        below = -half[2] - local[..., 2]  # the spot's depth below the bottom face
        inside = (local[..., 0].abs() <= half[0]) & (local[..., 1].abs() <= half[1])
        return inside & (below <= SENSE_DEPTH) & (below >= -SENSE_DEPTH)

    def _show_dirt(self) -> None:
        """Put the spots left on the table and the wiped ones under it."""
        hidden = torch.tensor([0.0, 0.0, HIDDEN_Z], device=self.device)
        q = yaw_quaternion(self._patch[:, 2])
        for i, spot in enumerate(self.dirt):
            xyz = torch.where(self._dirt_left[:, i, None], self._dirt_xyz[:, i], self._dirt_xyz[:, i] + hidden)
            spot.set_pose(Pose.create_from_pq(xyz, q))

    def dirt_left(self) -> torch.Tensor:
        """(num_envs, N) bool: the spots not yet wiped off."""
        return self._dirt_left.clone()

    def dirt_xyz(self) -> torch.Tensor:
        """(num_envs, N, 3) world centres of the spots (as placed, wiped or not)."""
        return self._dirt_xyz.clone()

    def patch(self) -> torch.Tensor:
        """(num_envs, 3): the dirt patch's centre x, y and yaw."""
        return self._patch.clone()

    def evaluate(self) -> dict[str, torch.Tensor]:
        left = self._dirt_left.sum(dim=1)
        return dict(success=left == 0, dirt_left=left, variation=self._variation.clone())

    # ------------------------------------------------------------------ state (the spots left)
    def get_state_dict(self) -> dict:
        state = super().get_state_dict()
        state["task"] = dict(state["task"], dirt_xyz=self._dirt_xyz.clone(), dirt_left=self._dirt_left.clone(),
                             patch=self._patch.clone())
        return state

    def set_state_dict(self, state: dict, env_idx: torch.Tensor | None = None) -> None:
        super().set_state_dict(state, env_idx)
        task = state.get("task")
        if task is not None and "dirt_left" in task:
            idx = slice(None) if env_idx is None else env_idx
            self._dirt_xyz[idx] = torch.as_tensor(task["dirt_xyz"], device=self.device).float()
            self._dirt_left[idx] = torch.as_tensor(task["dirt_left"], device=self.device).bool()
            self._patch[idx] = torch.as_tensor(task["patch"], device=self.device).float()
            self._show_dirt()

"""Closed-loop evaluation: a trained policy acts keyframe by keyframe in a ManiSkill task.

At each keyframe step the task state is rendered by a camera twin of the physics env (the cameras are only drawn
when the policy needs an observation), the policy predicts the next keyframe pose, gripper state and
ignore-collision flag, the motion planner (the demonstrators' screw planner) moves the arm there, and then the
gripper opens or closes. An episode ends on success or after ``max_keyframes`` steps. SAM2Act+ keeps its memory
across the steps of one episode and is reset at the start of the next (``policy.reset()``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import sapien
import torch

import tasks  # noqa: F401  (registers the task pack)
from eval.open_loop import predict_step
from sam2act_ms.models.policy import SAM2ActPolicy
from sam2act_ms.models.sam2act_plus import SAM2ActPlus
from tasks.planner import PlanningFailed, ScriptedArm
from tasks.recording.render import ObservationRenderer
from tasks.memorybench.base import balanced_variation

Policy = SAM2ActPolicy | SAM2ActPlus


@dataclass
class EpisodeResult:
    task: str
    seed: int
    variation: int
    success: bool
    keyframes: int  # policy steps taken
    planning_failures: int  # predicted poses the planner could not reach (the arm stays; the gripper still acts)
    seconds: float
    subgoals: dict[str, bool] = field(default_factory=dict)  # latched flags of evaluate() at the end
    steps: list[dict] = field(default_factory=list)  # per policy step: what it predicted, where the gripper got to


def _rounded(x: Any) -> list[float]:
    return np.round(np.asarray(torch.as_tensor(x).detach().cpu(), np.float64).reshape(-1), 4).tolist()


class Rollout:
    """One task's physics env (state only, ``pd_joint_pos``) and its camera twin, built once, reused per episode."""

    def __init__(self, env_id: str, image_size: int, perturbation: list[str] | None = None):
        kwargs: dict[str, Any] = {} if not perturbation else {"perturbation": list(perturbation)}
        self.env_id = env_id
        self.physics = gym.make(env_id, obs_mode="none", render_backend="none", control_mode="pd_joint_pos",
                                **kwargs)
        self.camera = ObservationRenderer(env_id, image_size=image_size, **kwargs)

    def observe(self) -> dict:
        """The camera observation (batched, as ``env.get_obs()``) of the physics env's current state."""
        camera = self.camera.env.unwrapped
        camera.set_state_dict(self.physics.unwrapped.get_state_dict())
        return camera.get_obs()

    def run(self, policy: Policy, seed: int, max_keyframes: int, frames: list[np.ndarray] | None = None,
            variation: int | None = None) -> EpisodeResult:
        """One episode from ``reset(seed=seed)`` in ``variation`` (default: ``balanced_variation(seed)``, so
        consecutive seeds cover the variations evenly); appends the front camera image of each step to ``frames``."""
        start = time.perf_counter()
        options: dict[str, Any] = {"reconfigure": True}
        num_variations = getattr(self.physics.unwrapped, "num_variations", None)
        if variation is None and num_variations is not None:
            variation = balanced_variation(seed, num_variations)
        if variation is not None:
            options["variation"] = int(variation)
        self.physics.reset(seed=seed, options=options)
        self.camera.env.reset(seed=seed, options=options)
        task = self.physics.unwrapped
        instruction = task.instruction
        arm = ScriptedArm(self.physics)
        policy.reset()
        failures, steps, gripper_open = 0, 0, True
        trace: list[dict] = []
        success = False
        for steps in range(1, max_keyframes + 1):
            obs = self.observe()
            if frames is not None:
                frames.append(obs["sensor_data"]["front"]["rgb"][0].cpu().numpy())
            position, quaternion, want_open, ignore, coarse = predict_step(policy, obs, instruction)
            planned = True
            try:
                arm.move(sapien.Pose(p=position, q=quaternion), ignore_collision=ignore)
            except PlanningFailed:
                failures += 1
                planned = False
            if want_open != gripper_open:
                arm.open_gripper() if want_open else arm.close_gripper()
                gripper_open = want_open
            trace.append({"position": _rounded(position), "quaternion": _rounded(quaternion),
                          "coarse_position": None if np.isnan(coarse).any() else _rounded(coarse),
                          "gripper_open": want_open, "ignore_collision": ignore, "planned": planned,
                          "reached_tcp_pose": _rounded(task.agent.tcp.pose.raw_pose[0])})
            if bool(task.evaluate()["success"][0]):
                success = True
                break
        if frames is not None:
            frames.append(self.observe()["sensor_data"]["front"]["rgb"][0].cpu().numpy())
        flags = {k: bool(v[0]) for k, v in task.evaluate().items() if torch.is_tensor(v) and v.dtype == torch.bool}
        return EpisodeResult(self.env_id, seed, int(task.variation[0]), success, steps, failures,
                             round(time.perf_counter() - start, 2), flags, trace)

    def close(self) -> None:
        self.physics.close()
        self.camera.close()


__all__ = ["EpisodeResult", "Rollout"]

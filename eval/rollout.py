"""Closed-loop evaluation: a trained policy acts keyframe by keyframe in a ManiSkill task.

At each keyframe step the task state is rendered by a camera twin of the physics env (the cameras are only drawn
when the policy needs an observation), the policy predicts the next keyframe pose, gripper state and
ignore-collision flag, and :class:`KeyframeExecutor` carries it out: the demonstrators' scripted arm moves there
(on MemoryBench ending in the pose's canonical joint configuration, whatever the path: ``tasks.planner``), then the
gripper opens or closes. An episode ends on success or after ``max_keyframes`` steps. The policy is a
``sam2act_ms.models.protocol.KeyframePolicy``, reset at the start of each episode with its seed
(``policy.reset(seed)``): SAM2Act+ keeps its memory across the steps of one episode, the random baseline draws the
episode's own poses.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable

import gymnasium as gym
import numpy as np
import sapien
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from eval.prediction import predict_step
from eval.video import EpisodeVideo, Prediction
from sam2act_ms.data.episode import map_nested
from sam2act_ms.models.protocol import KeyframePolicy
from tasks.planner import PlanningFailed, ScriptedArm
from tasks.recording.render import ObservationRenderer
from tasks.base import balanced_variation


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
    steps: list[dict] = field(default_factory=list)  # per policy step: the robot it saw, what it predicted, where
    # the gripper got to
    closed_loop_decision: dict | None = None  # MemoryBench: the first post-cue decision (``closed_loop_decision``)


def _rounded(x: Any, decimals: int = 4) -> list[float]:
    return np.round(np.asarray(torch.as_tensor(x).detach().cpu(), np.float64).reshape(-1), decimals).tolist()


class KeyframeExecutor:
    """Carries out keyframe actions in a physics env (``pd_joint_pos``): the scripted arm of the demonstrators
    moves the TCP to the predicted pose, then the gripper opens or closes if the prediction says so.

    Closed-loop evaluation and the tests' keyframe replays drive a task through this one class."""

    def __init__(self, env: gym.Env):
        self.task = env.unwrapped
        self.arm = ScriptedArm(env)
        self.gripper_open = True

    def robot_state(self) -> dict:
        """The arm's joints (7, rad) and the two finger joints (m) now: what the cameras and proprio show."""
        qpos = self.task.agent.robot.get_qpos()[0]
        return {"joints": _rounded(qpos[:7], 6), "fingers": _rounded(qpos[7:9], 6)}

    def act(self, position: np.ndarray, quaternion: np.ndarray, gripper_open: bool,
            ignore_collision: bool) -> bool:
        """Move to the pose (wxyz quaternion), then set the gripper; returns False when the planner could not reach
        the pose (the arm stays where it is; the gripper still acts)."""
        planned = True
        try:
            self.arm.move(sapien.Pose(p=position, q=quaternion), ignore_collision=ignore_collision)
        except PlanningFailed:
            planned = False
        if gripper_open != self.gripper_open:
            self.arm.open_gripper() if gripper_open else self.arm.close_gripper()
            self.gripper_open = gripper_open
        return planned


def subgoal_flags(task) -> dict[str, bool]:
    """The boolean flags of ``task.evaluate()`` now (the latched subgoals, ``success``)."""
    return {k: bool(v[0]) for k, v in task.evaluate().items() if torch.is_tensor(v) and v.dtype == torch.bool}


class _EveryNSteps(gym.Wrapper):
    """Calls ``callback()`` after every ``n``-th ``step`` (what a video films between keyframes)."""

    def __init__(self, env: gym.Env, n: int, callback: Callable[[], None]):
        super().__init__(env)
        self.n, self.callback, self.steps = n, callback, 0

    def step(self, action):
        out = self.env.step(action)
        self.steps += 1
        if self.steps % self.n == 0:
            self.callback()
        return out


def _cue_seen(task) -> bool:
    """The memory cue (MemoryBench's button press) has happened before this observation."""
    return subgoal_flags(task).get("button_pressed", False)


DECISION_RADIUS = 0.03  # m: a predicted target this close to a variation's decision target is a decision


def closed_loop_decision(task, trace: list[dict]) -> dict:
    """Which variation the policy went for at its first memory decision after the cue.

    The first step observed after the cue whose predicted position lies within ``DECISION_RADIUS`` of some
    variation's decision target (``task.decision_targets()``: where the demonstrator's memory-decision motions go,
    per variation) is the decision; the variation whose targets lie nearest is the one chosen. -> ``{"outcome":
    "right" | "wrong" | "never reached", "step": policy step or None, "chosen": variation or None, "distance_m"}``.
    The home pose lies 4.9 cm from ReopenDrawer's nearest decision target (the bottom drawer's approach), hence
    3 cm."""
    targets = task.decision_targets()[0].cpu().numpy()  # (V, K, 3)
    for step, record in enumerate(trace, start=1):
        if not record["cue_seen"]:
            continue
        distance = np.linalg.norm(targets - np.asarray(record["position"]), axis=2).min(axis=1)  # (V,)
        if distance.min() < DECISION_RADIUS:
            chosen = int(distance.argmin())
            return {"outcome": "right" if chosen == int(task.variation[0]) else "wrong", "step": step,
                    "chosen": chosen, "distance_m": round(float(distance.min()), 4)}
    return {"outcome": "never reached", "step": None, "chosen": None, "distance_m": None}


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

    def pictures(self, cameras: list[str]) -> dict:
        """The physics env's current state seen by ``cameras`` only, RGB only: ``{"sensor_data": {camera: {"rgb":
        (1, H, W, 3) uint8}}, "sensor_param": {camera: ...}}``, as in ``observe()`` (what a video needs between
        keyframes; ``observe`` draws every camera, depth too)."""
        camera = self.camera.env.unwrapped
        camera.set_state_dict(self.physics.unwrapped.get_state_dict())
        for obj in camera._hidden_objects:
            obj.hide_visual()
        camera.scene.update_render(update_sensors=True, update_human_render_cameras=False)
        seen: dict = {"sensor_data": {}, "sensor_param": {}}
        for name in cameras:
            sensor = camera._sensors[name]
            sensor.capture()
            seen["sensor_data"][name] = sensor.get_obs(rgb=True, depth=False, position=False, segmentation=False)
            seen["sensor_param"][name] = sensor.get_params()  # a wrist camera moves
        return seen

    def run(self, policy: KeyframePolicy, seed: int, max_keyframes: int, frames: list[np.ndarray] | None = None,
            variation: int | None = None, states: list[dict] | None = None,
            video: EpisodeVideo | None = None) -> EpisodeResult:
        """One episode from ``reset(seed=seed)`` in ``variation`` (default: ``balanced_variation(seed)``, so
        consecutive seeds cover the variations evenly); appends the front camera image of each step to ``frames``
        and the physics state (``get_state_dict()``, numpy) each step was predicted from to ``states``, and films
        it into ``video`` (``eval.video``: the cameras are drawn between keyframes only then)."""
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
        env = self.physics
        if video is not None:
            env = _EveryNSteps(env, video.options.every,
                               lambda: video.moving(self.pictures(video.cameras), subgoal_flags(task)))
        executor = KeyframeExecutor(env)
        policy.reset(seed)
        failures, steps = 0, 0
        trace: list[dict] = []
        success = False
        for steps in range(1, max_keyframes + 1):
            obs = self.observe()
            if frames is not None:
                frames.append(obs["sensor_data"]["front"]["rgb"][0].cpu().numpy())
            seen = {**executor.robot_state(), "cue_seen": _cue_seen(task)}
            if states is not None:
                states.append(map_nested(task.get_state_dict(), lambda x: x.cpu().numpy()))
            position, quaternion, want_open, ignore, coarse = predict_step(policy, obs, instruction)
            if video is not None:
                if steps == 1:
                    video.begin(f"{self.env_id} seed {seed} variation {int(task.variation[0])}", obs,
                                max_keyframes, subgoal_flags(task))
                video.keyframe(obs, Prediction(steps, position, want_open, ignore), subgoal_flags(task))
            planned = executor.act(position, quaternion, want_open, ignore)
            failures += not planned
            trace.append({**seen, "position": _rounded(position), "quaternion": _rounded(quaternion),
                          "coarse_position": None if np.isnan(coarse).any() else _rounded(coarse),
                          "gripper_open": want_open, "ignore_collision": ignore, "planned": planned,
                          "reached_tcp_pose": _rounded(task.agent.tcp.pose.raw_pose[0])})
            if bool(task.evaluate()["success"][0]):
                success = True
                break
        flags = subgoal_flags(task)
        if frames is not None or video is not None:
            last = self.observe()
            if frames is not None:
                frames.append(last["sensor_data"]["front"]["rgb"][0].cpu().numpy())
            if video is not None:
                video.end(last, flags, steps)
        decision = closed_loop_decision(task, trace) if hasattr(task, "decision_targets") else None
        return EpisodeResult(self.env_id, seed, int(task.variation[0]), success, steps, failures,
                             round(time.perf_counter() - start, 2), flags, trace, decision)

    def close(self) -> None:
        self.physics.close()
        self.camera.close()


__all__ = ["EpisodeResult", "KeyframeExecutor", "Rollout", "closed_loop_decision", "subgoal_flags"]

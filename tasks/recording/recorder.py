"""DemoRecorder: a gymnasium wrapper that records everything a scripted demonstrator does."""
from __future__ import annotations

import copy
from typing import Any

import gymnasium
import numpy as np
import torch

from sam2act_ms.data.episode import Trajectory, stack_nested

SUPPORTED_CONTROL_MODES = ("pd_joint_pos",)
FINGER_OPEN_THRESHOLD = 0.04
"""Panda: summed finger joint positions (0..0.08 m) above which the gripper counts as open at state 0."""


def _unbatch(x: Any, name: str) -> np.ndarray:
    array = x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)
    if array.ndim == 0 or array.shape[0] != 1:
        raise ValueError(f"state leaf {name!r} must be batched with num_envs=1 (shape (1, ...)), got {array.shape}")
    return array[0]


def _unbatch_state(state: dict, prefix: str = "") -> dict:
    return {
        k: _unbatch_state(v, f"{prefix}{k}/") if isinstance(v, dict) else _unbatch(v, prefix + k)
        for k, v in state.items()
    }


MAX_DEMO_STEPS = 5000
"""Control steps a demonstrator may take before it is stopped (a MemoryBench demo takes about 700, a Colosseum
one 200-450): one seed whose motions cannot converge must not stall or exhaust a generation run."""


class DemoBudgetExceeded(RuntimeError):
    """The demonstrator used up its step budget (``DemoRecorder.max_steps``): the seed is recorded as failed."""


class DemoRecorder(gymnasium.Wrapper):
    """Wraps a state-only env (obs_mode 'state_dict' or 'none', render_backend 'none', control_mode
    'pd_joint_pos', num_envs=1) and records every step.

    The demonstrator calls ``reset(seed=..., options={'variation': k})`` on it and drives it with ``step``
    (e.g. through ``PandaArmMotionPlanningSolver(recorder, ...)``). Recorded per state: the full
    ``env.unwrapped.get_state_dict()`` (tasks add their non-sim state there), qpos, qvel, tcp pose, the
    gripper command and the info flags; per action: the action and the current annotations: ignore-collision
    (``set_ignore_collision``, before each motion segment) and memory decision (``set_memory_decision``: the
    motion's goal depends on the episode's variation and comes after the cue).

    A demo is stopped with :class:`DemoBudgetExceeded` at its ``max_steps``-th step (its record, and memory, are
    bounded); ``tasks.generate`` records the seed as failed with that reason.

    Every reset rebuilds the scene (``options["reconfigure"] = True``): PhysX keeps contact caches across
    plain resets, so without it a demo would depend (at the 1e-6 level, growing through contacts) on the
    episodes run before it in the same process.
    """

    def __init__(self, env: gymnasium.Env, max_steps: int = MAX_DEMO_STEPS):
        super().__init__(env)
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.max_steps = max_steps
        base = env.unwrapped
        if base.num_envs != 1:
            raise ValueError(f"DemoRecorder records one env, got num_envs={base.num_envs}")
        if base.control_mode not in SUPPORTED_CONTROL_MODES:
            raise ValueError(
                f"DemoRecorder needs control_mode in {SUPPORTED_CONTROL_MODES}, got {base.control_mode!r}"
            )
        self.clear()

    def clear(self) -> None:
        """Forget the current record (the next reset starts a new one)."""
        self._ignore_collision = False
        self._memory_decision = False
        self.failure: tuple[int, str] | None = None
        self._reset_kwargs: dict | None = None
        self._states: list[dict] = []
        self._actions: list[np.ndarray] = []
        self._flags: list[bool] = []
        self._memory_flags: list[bool] = []
        self._terminated: list[bool] = []
        self._truncated: list[bool] = []
        self._robot: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._infos: list[dict[str, np.ndarray]] = []
        self._info_keys: tuple[str, ...] = ()

    @property
    def num_steps(self) -> int:
        """Actions recorded since the last reset."""
        return len(self._actions)

    @property
    def has_record(self) -> bool:
        """True once reset(seed=...) was called since the last clear()."""
        return self._reset_kwargs is not None

    def set_ignore_collision(self, flag: bool) -> None:
        """Mark the following actions as part of a motion that may ignore collisions (RVT's flag)."""
        self._ignore_collision = bool(flag)

    def note_failure(self, message: str) -> None:
        """The demonstrator gives up here: keep the step and its reason (``failure``) for the failure record."""
        self.failure = (self.num_steps, str(message))

    def failure_reason(self) -> str:
        """Why the demonstrator returned False: the planner's message and the step (``note_failure``), or the
        subgoals it reached."""
        if self.failure is not None:
            step, message = self.failure
            return f"planning failed at step {step}: {message}"
        if not self.has_record:
            return "demonstrator returned False before resetting the env"
        flags = {k: bool(v[0]) for k, v in self.env.unwrapped.evaluate().items()
                 if isinstance(v, torch.Tensor) and v.dtype == torch.bool}
        return f"demonstrator returned False after {self.num_steps} steps; end flags {flags}"

    def set_memory_decision(self, flag: bool) -> None:
        """Mark the following actions as moving to a goal that depends on the variation (after the cue)."""
        self._memory_decision = bool(flag)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is None:
            raise ValueError("DemoRecorder needs a seeded reset (seed=int) so the episode can be reproduced")
        options = {**copy.deepcopy(options or {}), "reconfigure": True}
        obs, info = self.env.reset(seed=seed, options=options)
        self.clear()
        self._reset_kwargs = {"seed": int(seed), "options": options}
        self._info_keys = tuple(k for k, v in info.items() if isinstance(v, torch.Tensor) and v.numel() == 1)
        self._record_state(info)
        return obs, info

    def step(self, action):
        if not self.has_record:
            raise RuntimeError("call reset(seed=...) on the DemoRecorder before step")
        if self.num_steps >= self.max_steps:
            raise DemoBudgetExceeded(f"the demonstrator used its budget of {self.max_steps} control steps "
                                     f"(seed {self._reset_kwargs['seed']})")
        obs, reward, terminated, truncated, info = self.env.step(action)
        action_np = action.detach().cpu().numpy() if isinstance(action, torch.Tensor) else np.asarray(action)
        self._actions.append(action_np.reshape(-1).astype(np.float32))
        self._flags.append(self._ignore_collision)
        self._memory_flags.append(self._memory_decision)
        self._terminated.append(bool(np.asarray(terminated).reshape(-1)[0]))
        self._truncated.append(bool(np.asarray(truncated).reshape(-1)[0]))
        self._record_state(info)
        return obs, reward, terminated, truncated, info

    def _record_state(self, info: dict) -> None:
        base = self.env.unwrapped
        self._states.append(_unbatch_state(base.get_state_dict()))
        robot = base.agent.robot
        self._robot.append(
            (
                robot.get_qpos()[0].cpu().numpy().astype(np.float32),
                robot.get_qvel()[0].cpu().numpy().astype(np.float32),
                base.agent.tcp.pose.raw_pose[0].cpu().numpy().astype(np.float32),
            )
        )
        missing = [k for k in self._info_keys if k not in info]
        if missing:
            raise KeyError(f"info lost keys {missing} after reset; every step must report the same flags")
        self._infos.append({k: info[k].reshape(()).cpu().numpy() for k in self._info_keys})

    def trajectory(self) -> Trajectory:
        """The record since the last reset."""
        if not self.has_record:
            raise RuntimeError("nothing recorded: reset(seed=...) was not called since the last clear()")
        base = self.env.unwrapped
        qpos, qvel, tcp = (np.stack(x) for x in zip(*self._robot))
        num_steps = len(self._actions)
        actions = np.stack(self._actions) if num_steps else np.zeros((0, base.action_space.shape[-1]), np.float32)
        gripper_open = np.empty(num_steps + 1, dtype=bool)
        gripper_open[0] = qpos[0, 7:9].sum() > FINGER_OPEN_THRESHOLD
        gripper_open[1:] = actions[:, -1] > 0
        return Trajectory(
            env_id=base.spec.id if base.spec is not None else type(base).__name__,
            reset_kwargs=copy.deepcopy(self._reset_kwargs),
            control_mode=base.control_mode,
            control_freq=float(base.control_freq),
            actions=actions,
            env_states=stack_nested(self._states),
            qpos=qpos,
            qvel=qvel,
            tcp_pose=tcp,
            gripper_open=gripper_open,
            ignore_collision=np.asarray(self._flags, dtype=bool),
            memory_decision=np.asarray(self._memory_flags, dtype=bool),
            terminated=np.asarray(self._terminated, dtype=bool),
            truncated=np.asarray(self._truncated, dtype=bool),
            info=stack_nested(self._infos) if self._info_keys else {},
        )

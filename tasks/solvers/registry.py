"""Scripted demonstrators by env id.

A demonstrator gets a :class:`~tasks.recording.recorder.DemoRecorder` around a state-only env, a seed and an
optional variation. It resets the env itself (``env.reset(seed=seed, options={"variation": variation})``
or without options when ``variation`` is None), drives it to completion and returns whether it solved
the task. Task modules register theirs with ``@register_demonstrator("TaskId-v1")`` at import time;
``import tasks.envs`` imports them.
"""
from __future__ import annotations

import importlib

import gymnasium as gym
from mani_skill.utils.registration import REGISTERED_ENVS

from sam2act_ms.utils.cli import InputError
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from tasks.recording.recorder import DemoRecorder

Demonstrator = Callable[["DemoRecorder", int, "int | None"], bool]

_DEMONSTRATORS: dict[str, Demonstrator] = {}
_BUILTIN_MODULES = ("tasks.envs", "tasks.solvers.pick_cube")
"""Imported on first lookup: the project's task pack and the PickCube-v1 reference demonstrator."""


def register_demonstrator(env_id: str) -> Callable[[Demonstrator], Demonstrator]:
    def decorator(fn: Demonstrator) -> Demonstrator:
        existing = _DEMONSTRATORS.get(env_id)
        if existing is not None and existing is not fn:
            raise ValueError(f"a demonstrator for {env_id!r} is already registered ({existing.__module__})")
        _DEMONSTRATORS[env_id] = fn
        return fn

    return decorator


def registered_demonstrators() -> list[str]:
    for module in _BUILTIN_MODULES:
        importlib.import_module(module)
    return sorted(_DEMONSTRATORS)


def get_demonstrator(env_id: str) -> Demonstrator:
    known = registered_demonstrators()
    if env_id not in _DEMONSTRATORS:
        raise ValueError(f"no demonstrator for task {env_id!r}; registered tasks: {known}")
    return _DEMONSTRATORS[env_id]


def check_task(task: str, variation: int | None = None) -> None:
    """Raise InputError (a ValueError) unless ``task`` is a ManiSkill env id with a registered demonstrator (and
    ``variation``, if given, one of its variations)."""
    known = registered_demonstrators()
    if task not in known:
        registered = "registered with ManiSkill but has no demonstrator" if task in REGISTERED_ENVS else "unknown"
        raise InputError(f"task {task!r} is {registered}; registered tasks: {known}")
    if task not in REGISTERED_ENVS:
        raise ValueError(f"task {task!r} has a demonstrator but no ManiSkill env; did `import tasks.envs` register it?")
    if variation is not None:
        env = gym.make(task, obs_mode="none", render_backend="none")
        count = getattr(env.unwrapped, "num_variations", None)
        env.close()
        if count is None:
            raise InputError(f"task {task!r} has no variations; leave variation out (null)")
        if not 0 <= variation < count:
            raise InputError(f"variation {variation} out of range for {task}: allowed 0..{count - 1}")

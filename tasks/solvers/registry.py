"""Scripted demonstrators by env id.

A demonstrator gets a :class:`~tasks.recording.recorder.DemoRecorder` around a state-only env, a seed and an
optional variation. It resets the env itself (``env.reset(seed=seed, options={"variation": variation})``
or without options when ``variation`` is None), drives it to completion and returns whether it solved
the task. Task modules register theirs with ``@register_demonstrator("TaskId-v1")`` at import time;
``import tasks`` must import them.
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from tasks.recording.recorder import DemoRecorder

Demonstrator = Callable[["DemoRecorder", int, "int | None"], bool]

_DEMONSTRATORS: dict[str, Demonstrator] = {}
_BUILTIN_MODULES = ("tasks", "tasks.solvers.pick_cube")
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

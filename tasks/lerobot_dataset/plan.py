"""Which demos an export holds: the committed successful demos of the chosen tasks, in task and seed order, checked
to share cameras, image size and control frequency, with the frames each one gives at the stride."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from sam2act_ms.data.episode import ARM_JOINTS, Episode
from sam2act_ms.data.episode_file import EPISODES_DIRNAME, episode_paths, iter_episodes
from sam2act_ms.utils.cli import InputError, MissingInputError


@dataclass
class Source:
    """One demo to export and where its frames go in the dataset."""

    index: int  # episode_index
    task: str  # env id
    seed: int
    json_path: Path
    length: int  # frames: ceil(T / stride), T control steps
    start: int  # global index of its first frame
    instruction: str
    variation: int | None
    num_keyframes: int
    h5_sha256: str

    def identity(self) -> dict:
        """What makes a committed episode of the export this demo's."""
        return {"task": self.task, "seed": self.seed, "h5_sha256": self.h5_sha256}


@dataclass
class Plan:
    sources: list[Source]
    stride: int
    control_freq: float  # Hz
    fps: int  # control_freq / stride
    cameras: list[str]
    joint_names: list[str]  # observation.state's
    action_names: list[str]  # the arm joints' targets, then the gripper command


def plan_export(demos: Path, tasks: list[str] | None, stride: int | None) -> Plan:
    """The committed successful demos under ``demos/<task>/episodes`` (``tasks``: those tasks; None: every task
    folder) in task and seed order, checked to share cameras, image size and control frequency."""
    task_dirs = [demos / t for t in tasks] if tasks else sorted(p.parent for p in demos.glob(f"*/{EPISODES_DIRNAME}"))
    missing = [d.name for d in task_dirs if not (d / EPISODES_DIRNAME).is_dir()]
    if missing:
        raise MissingInputError(f"tasks: no {missing} demos under demos={str(demos)!r}")
    episodes = [(d, e) for d in task_dirs for e in iter_episodes(d, load_observations=False)]
    if not episodes:
        raise MissingInputError(f"demos={str(demos)!r}: no committed successful episodes in {task_dirs}")
    first = episodes[0][1].meta
    shared = ("cameras", "image_size", "control_freq", "joint_names")
    for task_dir, e in episodes:
        differ = [k for k in shared if e.meta.get(k) != first.get(k)]
        if differ:
            raise InputError(f"{task_dir.name} seed {e.seed} differs from the first episode in {differ}: export "
                             f"them apart")
    stride = stride or _common_obs_every([e for _, e in episodes])
    control_freq = float(first["control_freq"])
    fps = control_freq / stride
    if fps != int(fps):
        raise InputError(f"stride={stride}: LeRobot's fps must be a whole number, and {control_freq:g} Hz / "
                         f"{stride} is not")
    sources, start = [], 0
    for index, (task_dir, e) in enumerate(episodes):
        json_path = episode_paths(task_dir, e.seed)["json"]
        length = math.ceil(e.trajectory.num_steps / stride)
        sources.append(Source(index, e.trajectory.env_id, e.seed, json_path, length, start,
                              e.meta["instruction"], e.meta.get("variation"), len(e.keyframes),
                              json.loads(json_path.read_text())["sam2act_ms"]["h5_sha256"]))
        start += length
    joint_names = list(first["joint_names"])
    action_names = joint_names[:ARM_JOINTS] + ["gripper"]
    action_dim = episodes[0][1].trajectory.actions.shape[1]
    if len(action_names) != action_dim:
        raise InputError(f"actions have {action_dim} values; expected {len(action_names)} ({action_names})")
    return Plan(sources, stride, control_freq, int(fps), list(first["cameras"]), joint_names, action_names)


def _common_obs_every(episodes: list[Episode]) -> int:
    values = sorted({int(e.meta["obs_every"]) for e in episodes})
    if len(values) > 1:
        raise InputError(f"the demos were rendered every {values} states: give stride")
    return values[0]

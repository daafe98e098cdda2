"""Export demonstrations as a LeRobot dataset, format v3.0 (what ``lerobot`` 0.4's ``LeRobotDataset`` reads).

    python -m tasks.export_lerobot demos=data/demos out=data/lerobot/demos [tasks=ReopenDrawer-v1,...] [stride=10]

One LeRobot frame every ``stride`` control steps (default: the demos' ``obs_every``, whose states are already
rendered; a smaller stride renders the states in between from their ``env_states``), so ``fps`` = control
frequency / stride, a whole number. Frame i of an episode shows state t = i * stride:

- ``observation.images.<camera>``: each camera's RGB, one H.264 MP4 per episode and camera;
- ``observation.state``: the 9 joint positions (7 arm joints, 2 fingers); ``observation.tcp_pose``: x y z qw qx qy qz;
- ``action``: the 7 arm joint targets and the gripper command at the frame's last control step (at stride 1, the
  action taken from state t);
- ``keyframe``: the frame holds a keyframe state (t <= k < t + stride; the last frame also holds the final state);
  ``memory_decision`` and ``ignore_collision``: the demonstrator's annotations of the frame's control steps;
- the task is the episode's instruction; ``meta/episodes`` also holds each episode's ``env_id``, ``seed``,
  ``variation``, keyframe count and its source h5 with that file's sha256.

The ManiSkill h5 stays the source of truth (replay needs its ``env_states``; depth and the camera parameters are
there too); ``meta/info.json`` says so in its ``sam2act_ms`` block. The export is written into a hidden
``.<out>.partial`` folder beside ``out``, episode by episode (an interrupted export resumes there), then renamed
onto ``out``; an ``out`` that holds this export of the same demos is left as it is. The work lives in
:mod:`tasks.lerobot_dataset`.
"""
from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path

from sam2act_ms.utils.cli import (InputError, MissingInputError, at_least, check_output_dir, command_name,
                                  input_errors, parse_command, setting)

PROG = "tasks.export_lerobot"


@dataclass
class ExportLerobotConfig:
    demos: str = setting(help="demos root of tasks.generate (<demos>/<task>/episodes)")
    out: str = setting(help="the LeRobot dataset folder to write")
    tasks: list[str] | None = setting(None, help="task folders under demos to export (null: all of them)")
    stride: int | None = setting(None, help="control steps per LeRobot frame; it must divide the control frequency "
                                            "(null: the demos' obs_every: no rendering)")

    def check(self) -> None:
        missing = [m for m in ("pyarrow", "pandas") if importlib.util.find_spec(m) is None]
        if missing:
            raise InputError(f"the export needs {' and '.join(missing)}: pip install -e '.[lerobot]'")
        if not Path(self.demos).is_dir():
            raise MissingInputError(f"demos={self.demos!r}: no such folder")
        if self.tasks is not None and not self.tasks:
            raise InputError("tasks is empty: name task folders under demos, or null for all of them")
        at_least("stride", self.stride, 1)
        check_output_dir(self.out, "out")


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, ExportLerobotConfig, argv)
    from sam2act_ms.data.episode_file import CorruptEpisodeError
    from tasks.lerobot_dataset.export import export

    with input_errors(command_name(PROG), CorruptEpisodeError):
        info = export(config.demos, config.out, config.tasks, config.stride)
    print(f"{info['total_episodes']} episodes, {info['total_frames']} frames at {info['fps']} fps "
          f"(LeRobot {info['codebase_version']}) -> {config.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

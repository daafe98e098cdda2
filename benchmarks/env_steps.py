"""Throughput of the task pack: env steps/s (state-only and with every camera) and demos/minute.

    python -m benchmarks.env_steps [tasks=ReopenDrawer-v1,PickCube-v1] [steps=300] [render_steps=30] [episodes=3]

Measures, per task, in this process (one CPU worker):

* state-only steps/s: obs_mode 'state', no renderer, pd_joint_pos, a slow sinusoidal arm motion;
* camera steps/s: obs_mode 'rgb+depth' with every camera of the task rendered on the CPU each step;
* demos/minute of the demonstrator alone (state-only), and of the whole ``tasks.generate`` pipeline
  (demonstrator, keyframes, rendering every 10th state and the keyframes, writing the episode).

Prints a Markdown table. Numbers depend on the machine and its load; nothing here asserts a speed.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

from sam2act_ms.data.task_ids import MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import InputError, at_least, command_name, input_errors, parse_command, setting

PROG = "benchmarks.env_steps"


@dataclass
class EnvStepsConfig:
    tasks: list[str] = setting(factory=lambda: list(MEMORYBENCH_TASKS),
                               help="env ids with a demonstrator (the task pack's, PickCube-v1)")
    steps: int = setting(300, help="state-only steps timed per task")
    render_steps: int = setting(30, help="camera steps timed per task")
    episodes: int = setting(3, help="demos timed per task (seeds 0 .. episodes-1)")
    image_size: int | None = setting(None, help="camera width = height in pixels (null: the task's)")

    def check(self) -> None:
        for name in ("steps", "render_steps", "episodes"):
            at_least(name, getattr(self, name), 1)
        at_least("image_size", self.image_size, 1)
        if not self.tasks:
            raise InputError("tasks is empty; name at least one env id")


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, EnvStepsConfig, argv)
    from tasks.solvers.registry import check_task

    with input_errors(command_name(PROG)):
        for task in config.tasks:
            check_task(task)
    from benchmarks.env_throughput import bench_task, markdown

    rows = [bench_task(task, config.steps, config.render_steps, config.episodes, config.image_size)
            for task in config.tasks]
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Render one picture per task for the README: the start, the moment of the button press, and the end of a
scripted demonstration, side by side.

    python -m tasks.demo_gallery [out=docs] [tasks=ReopenDrawer-v1,PutBlockBack-v1] [seed=0]

Each task's picture is ``<out>/task_<name>.png`` (``task_reopendrawer.png`` for ReopenDrawer-v1).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sam2act_ms.data.task_ids import MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import at_least, check_output_dir, parse_command, setting, some_of

PROG = "tasks.demo_gallery"


@dataclass
class DemoGalleryConfig:
    out: str = setting("docs", help="folder for the task_<name>.png pictures")
    tasks: list[str] = setting(factory=lambda: list(MEMORYBENCH_TASKS), help="MemoryBench tasks to picture")
    seed: int = setting(0, help="the demonstration's seed")

    def check(self) -> None:
        some_of("tasks", self.tasks, MEMORYBENCH_TASKS)
        at_least("seed", self.seed, 0)
        check_output_dir(self.out, "out")  # before the demonstrations run


def render_task_strip(env_id: str, seed: int = 0, size: int = 384) -> np.ndarray:
    """(size, 3*size, 3) uint8 RGB: start | button press | end of the scripted demo."""
    import cv2
    import gymnasium as gym

    import tasks.envs  # noqa: F401  (registers the task pack)
    from sam2act_ms.utils.image import tile
    from tasks.memorybench.base import CueStateCapture
    from tasks.solvers.registry import get_demonstrator

    demo_env = CueStateCapture(gym.make(env_id, obs_mode="none", render_backend="none", control_mode="pd_joint_pos"))
    if not get_demonstrator(env_id)(demo_env, seed, None):
        raise RuntimeError(f"the demonstrator failed on {env_id} seed {seed}; pick another seed")
    states = dict(demo_env.states, end=demo_env.unwrapped.get_state_dict())
    variation = int(demo_env.unwrapped.variation[0])
    demo_env.close()

    view_env = gym.make(env_id, obs_mode="none", render_mode="rgb_array", render_backend="cpu",
                        human_render_camera_configs=dict(width=size, height=size))
    view_env.reset(seed=seed, options={"variation": variation})
    panels = []
    for name in ("start", "press", "end"):
        view_env.unwrapped.set_state_dict(states[name])
        image = view_env.render()[0].cpu().numpy().copy()
        cv2.putText(image, name, (10, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 255, 255), 2, cv2.LINE_AA)
        panels.append(image)
    view_env.close()
    return tile(panels, columns=len(panels))


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, DemoGalleryConfig, argv)
    from tqdm import tqdm

    from sam2act_ms.utils.image import encode_png
    from sam2act_ms.utils.io import write_bytes_atomic

    for env_id in tqdm(config.tasks, desc="task gallery"):
        strip = render_task_strip(env_id, config.seed)
        path = Path(config.out) / f"task_{env_id.split('-')[0].lower()}.png"
        write_bytes_atomic(path, encode_png(strip))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Render the suite's picture for docs/tasks.md: per task, the start and the end of a scripted demonstration.

    python -m tasks.colosseum.gallery [out=docs/colosseum_suite.png] [seed=0] [size=256] [columns=3]
        [tasks=CloseBox-v1,...]
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from sam2act_ms.data.task_ids import COLOSSEUM_TASKS
from sam2act_ms.utils.cli import at_least, check_output_file, parse_command, setting, some_of

PROG = "tasks.colosseum.gallery"


@dataclass
class SuiteGalleryConfig:
    out: str = setting("docs/colosseum_suite.png", help="the PNG to write")
    tasks: list[str] = setting(factory=lambda: list(COLOSSEUM_TASKS), help="Colosseum tasks to picture, in order")
    seed: int = setting(0, help="the demonstrations' seed")
    size: int = setting(256, help="pixels per panel (at least 64, for the captions)")
    columns: int = setting(3, help="start/end pairs per row")

    def check(self) -> None:
        some_of("tasks", self.tasks, COLOSSEUM_TASKS)
        at_least("seed", self.seed, 0)
        at_least("size", self.size, 64)
        at_least("columns", self.columns, 1)
        check_output_file(self.out, "out")  # before minutes of demonstrations


def start_end_pair(env_id: str, seed: int, size: int) -> np.ndarray:
    """(size, 2*size, 3) uint8 RGB: the start and the end of the demo of ``seed``, captioned."""
    import cv2
    import gymnasium as gym

    import tasks.envs  # noqa: F401  (registers the task pack)
    from tasks.solvers.registry import get_demonstrator

    demo_env = gym.make(env_id, obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    demo_env.reset(seed=seed)
    start = demo_env.unwrapped.get_state_dict()
    if not get_demonstrator(env_id)(demo_env, seed, None):
        raise RuntimeError(f"the demonstrator failed on {env_id} seed {seed}; pick another seed")
    end, variation = demo_env.unwrapped.get_state_dict(), int(demo_env.unwrapped.variation[0])
    demo_env.close()
    view_env = gym.make(env_id, obs_mode="none", render_mode="rgb_array", render_backend="cpu",
                        human_render_camera_configs=dict(width=size, height=size))
    view_env.reset(seed=seed, options={"variation": variation})
    instruction = view_env.unwrapped.instruction
    panels = []
    for state in (start, end):
        view_env.unwrapped.set_state_dict(state)
        panels.append(view_env.render()[0].cpu().numpy().copy())
    view_env.close()
    pair = np.concatenate(panels, axis=1)
    for text, y in ((env_id, 20), (f'"{instruction}"', 42)):
        cv2.putText(pair, text, (8, y), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return pair


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, SuiteGalleryConfig, argv)
    from tqdm import tqdm

    from sam2act_ms.utils.image import encode_png
    from sam2act_ms.utils.io import write_bytes_atomic

    pairs = [start_end_pair(t, config.seed, config.size) for t in tqdm(config.tasks, desc="suite gallery")]
    pairs += [np.zeros_like(pairs[0])] * (-len(pairs) % config.columns)
    rows = [np.concatenate(pairs[i:i + config.columns], axis=1) for i in range(0, len(pairs), config.columns)]
    write_bytes_atomic(config.out, encode_png(np.concatenate(rows, axis=0)))
    print(f"wrote {config.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Render one picture per task for the README: the start, the moment of the button press, and the end of a
scripted demonstration, side by side.

    python -m tasks.demo_gallery --out docs [--task ReopenDrawer-v1 ...] [--seed 0]
"""
from __future__ import annotations

import sys
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
from tqdm import tqdm

import tasks
from sam2act_ms.utils.cli import check_output_dir, input_errors, make_parser, non_negative_int
from sam2act_ms.utils.image import encode_png, tile
from sam2act_ms.utils.io import write_bytes_atomic
from tasks.solvers.registry import get_demonstrator
from tasks.memorybench.base import CueStateCapture


def render_task_strip(env_id: str, seed: int = 0, size: int = 384) -> np.ndarray:
    """(size, 3*size, 3) uint8 RGB: start | button press | end of the scripted demo."""
    demo_env = CueStateCapture(gym.make(env_id, obs_mode="none", render_backend="none", control_mode="pd_joint_pos"))
    if not get_demonstrator(env_id)(demo_env, seed, None):
        raise RuntimeError(f"the demonstrator failed on {env_id} seed {seed}; pick another --seed")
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
    parser = make_parser("tasks.demo_gallery", __doc__)
    parser.add_argument("--out", type=Path, default=Path("docs"), help="folder for the task_<name>.png pictures")
    parser.add_argument("--task", nargs="*", default=list(tasks.MEMORYBENCH_TASKS), choices=list(tasks.MEMORYBENCH_TASKS),
                        help="tasks to picture")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="the demonstration's seed")
    args = parser.parse_args(argv)
    with input_errors(parser):
        check_output_dir(args.out, "--out")  # before the demonstrations run
    for env_id in tqdm(args.task, desc="task gallery"):
        strip = render_task_strip(env_id, args.seed)
        path = args.out / f"task_{env_id.split('-')[0].lower()}.png"
        write_bytes_atomic(path, encode_png(strip))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Render the suite's picture for docs/tasks.md: per task, the start and the end of a scripted demonstration.

    python -m tasks.colosseum.gallery --out docs/colosseum_suite.png [--seed 0] [--size 256] [--columns 3]
"""
from __future__ import annotations

import sys
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
from tqdm import tqdm

import tasks
from sam2act_ms.utils.cli import make_parser, non_negative_int
from sam2act_ms.utils.io import atomic_path
from tasks.solvers.registry import get_demonstrator


def start_end_pair(env_id: str, seed: int, size: int) -> np.ndarray:
    """(size, 2*size, 3) uint8 RGB: the start and the end of the demo of ``seed``, captioned."""
    demo_env = gym.make(env_id, obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    demo_env.reset(seed=seed)
    start = demo_env.unwrapped.get_state_dict()
    if not get_demonstrator(env_id)(demo_env, seed, None):
        raise RuntimeError(f"the demonstrator failed on {env_id} seed {seed}; pick another --seed")
    end, variation = demo_env.unwrapped.get_state_dict(), int(demo_env.unwrapped.variation[0])
    demo_env.close()
    view_env = gym.make(env_id, obs_mode="none", render_mode="rgb_array", render_backend="cpu",
                        human_render_camera_configs=dict(width=size, height=size))
    view_env.reset(seed=seed, options={"variation": variation})
    instruction = view_env.unwrapped.instruction
    panels = []
    for name, state in (("start", start), ("end", end)):
        view_env.unwrapped.set_state_dict(state)
        panels.append(view_env.render()[0].cpu().numpy().copy())
    view_env.close()
    pair = np.concatenate(panels, axis=1)
    for text, y in ((env_id, 20), (f'"{instruction}"', 42)):
        cv2.putText(pair, text, (8, y), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return pair


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("tasks.colosseum.gallery", __doc__)
    parser.add_argument("--out", type=Path, default=Path("docs/colosseum_suite.png"))
    parser.add_argument("--seed", type=non_negative_int, default=0)
    parser.add_argument("--size", type=int, default=256, help="pixels per panel")
    parser.add_argument("--columns", type=int, default=3, help="start/end pairs per row")
    args = parser.parse_args(argv)
    if args.size < 64 or args.columns < 1:
        parser.error(f"--size must be >= 64 and --columns >= 1, got {args.size} and {args.columns}")
    pairs = [start_end_pair(t, args.seed, args.size) for t in tqdm(tasks.COLOSSEUM_TASKS, desc="suite gallery")]
    blank = np.zeros_like(pairs[0])
    pairs += [blank] * (-len(pairs) % args.columns)
    rows = [np.concatenate(pairs[i:i + args.columns], axis=1) for i in range(0, len(pairs), args.columns)]
    with atomic_path(args.out) as tmp:
        ok, buf = cv2.imencode(".png", cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR))
        tmp.write_bytes(buf.tobytes())
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Contact sheet of the Colosseum perturbations of one task: the front camera at reset, for every setting
(``none``, the 14 factors, ``all``) and two seeds side by side.

    python -m tasks.perturbation_gallery --task PutBlockBack-v1 --out docs/colosseum_putblockback.png [--seeds 0 1] [--size 192]

A factor that does not apply to the task gets a grey "n/a" cell.
"""
from __future__ import annotations

import sys
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
from tqdm import tqdm

import tasks
from sam2act_ms.utils.cli import check_output_file, input_errors, make_parser, non_negative_int, positive_int
from sam2act_ms.utils.image import encode_png
from sam2act_ms.utils.io import write_bytes_atomic
from tasks.perturbations import SETTINGS, applicable_factors

LABEL_HEIGHT = 22
COLUMNS = 4


def render_settings(env_id: str, seeds: list[int], size: int = 192) -> dict[str, list[np.ndarray] | None]:
    """{setting: [front RGB (size, size, 3) uint8 per seed], or None where the factor does not apply}."""
    env = gym.make(env_id, obs_mode="rgb", render_backend="cpu",
                   sensor_configs={"front": dict(width=size, height=size)})
    applicable = set(applicable_factors(env_id)) | {"none", "all"}
    images: dict[str, list[np.ndarray] | None] = {}
    for setting in tqdm(SETTINGS, desc=f"gallery {env_id}"):
        if setting not in applicable:
            images[setting] = None
            continue
        env.unwrapped.set_perturbation(setting)
        images[setting] = [env.reset(seed=seed)[0]["sensor_data"]["front"]["rgb"][0].numpy() for seed in seeds]
    env.close()
    return images


def contact_sheet(images: dict[str, list[np.ndarray] | None], size: int, num_seeds: int) -> np.ndarray:
    """(rows * (LABEL_HEIGHT + size), COLUMNS * num_seeds * size, 3) uint8: one labelled cell per setting."""
    cell_w, cell_h = num_seeds * size, LABEL_HEIGHT + size
    rows = -(-len(images) // COLUMNS)
    sheet = np.full((rows * cell_h, COLUMNS * cell_w, 3), 255, dtype=np.uint8)
    for i, (setting, shots) in enumerate(images.items()):
        y, x = (i // COLUMNS) * cell_h, (i % COLUMNS) * cell_w
        if shots is None:
            sheet[y + LABEL_HEIGHT:y + cell_h, x:x + cell_w] = 200
            cv2.putText(sheet, "n/a", (x + cell_w // 2 - 20, y + LABEL_HEIGHT + size // 2), cv2.FONT_HERSHEY_SIMPLEX,
                        0.8, (90, 90, 90), 2, cv2.LINE_AA)
        else:
            sheet[y + LABEL_HEIGHT:y + cell_h, x:x + cell_w] = np.concatenate(shots, axis=1)
        cv2.putText(sheet, setting, (x + 6, y + LABEL_HEIGHT - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1,
                    cv2.LINE_AA)
    return sheet


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("tasks.perturbation_gallery", __doc__)
    parser.add_argument("--task", required=True, choices=list(tasks.MEMORYBENCH_TASKS), help="the task to show")
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write")
    parser.add_argument("--seeds", type=non_negative_int, nargs="+", default=[0, 1], help="one column per seed")
    parser.add_argument("--size", type=positive_int, default=192, help="pixels per front-camera image")
    args = parser.parse_args(argv)
    with input_errors(parser):
        check_output_file(args.out, "--out")  # before minutes of rendering
    sheet = contact_sheet(render_settings(args.task, args.seeds, args.size), args.size, len(args.seeds))
    write_bytes_atomic(args.out, encode_png(sheet, compression=9))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

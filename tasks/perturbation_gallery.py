"""Contact sheet of the Colosseum perturbations of one task: the front camera at reset, for every setting
(``none``, the 14 factors, ``all``) and two seeds side by side.

    python -m tasks.perturbation_gallery tasks=PutBlockBack-v1 out=docs/colosseum_putblockback.png [seeds=[0,1]]
        [size=192]

A factor that does not apply to the task gets a grey "n/a" cell.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from sam2act_ms.data.task_ids import MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import InputError, at_least, check_output_file, one_of, parse_command, setting

PROG = "tasks.perturbation_gallery"
LABEL_HEIGHT = 22
COLUMNS = 4


@dataclass
class PerturbationGalleryConfig:
    tasks: list[str] = setting(help="the MemoryBench task to show (one)")
    out: str = setting(help="the PNG to write")
    seeds: list[int] = setting(factory=lambda: [0, 1], help="the seeds to show, one column each")
    size: int = setting(192, help="pixels per front-camera image")

    def check(self) -> None:
        if len(self.tasks) != 1:
            raise InputError(f"tasks={self.tasks}: give exactly one task (one sheet per task)")
        one_of("tasks", self.tasks[0], MEMORYBENCH_TASKS)
        if not self.seeds:
            raise InputError("seeds is empty: give at least one seed")
        for seed in self.seeds:
            at_least("seeds", seed, 0)
        at_least("size", self.size, 1)
        check_output_file(self.out, "out")  # before minutes of rendering


def render_settings(env_id: str, seeds: list[int], size: int = 192) -> dict[str, list[np.ndarray] | None]:
    """{setting: [front RGB (size, size, 3) uint8 per seed], or None where the factor does not apply}."""
    import gymnasium as gym
    from tqdm import tqdm

    import tasks.envs  # noqa: F401  (registers the task pack)
    from tasks.perturbations import SETTINGS, applicable_factors

    env = gym.make(env_id, obs_mode="rgb", render_backend="cpu",
                   sensor_configs={"front": dict(width=size, height=size)})
    applicable = set(applicable_factors(env_id)) | {"none", "all"}
    images: dict[str, list[np.ndarray] | None] = {}
    for setting_name in tqdm(SETTINGS, desc=f"gallery {env_id}"):
        if setting_name not in applicable:
            images[setting_name] = None
            continue
        env.unwrapped.set_perturbation(setting_name)
        images[setting_name] = [env.reset(seed=seed)[0]["sensor_data"]["front"]["rgb"][0].numpy() for seed in seeds]
    env.close()
    return images


def contact_sheet(images: dict[str, list[np.ndarray] | None], size: int, num_seeds: int) -> np.ndarray:
    """(rows * (LABEL_HEIGHT + size), COLUMNS * num_seeds * size, 3) uint8: one labelled cell per setting."""
    import cv2

    cell_w, cell_h = num_seeds * size, LABEL_HEIGHT + size
    rows = -(-len(images) // COLUMNS)
    sheet = np.full((rows * cell_h, COLUMNS * cell_w, 3), 255, dtype=np.uint8)
    for i, (setting_name, shots) in enumerate(images.items()):
        y, x = (i // COLUMNS) * cell_h, (i % COLUMNS) * cell_w
        if shots is None:
            sheet[y + LABEL_HEIGHT:y + cell_h, x:x + cell_w] = 200
            cv2.putText(sheet, "n/a", (x + cell_w // 2 - 20, y + LABEL_HEIGHT + size // 2), cv2.FONT_HERSHEY_SIMPLEX,
                        0.8, (90, 90, 90), 2, cv2.LINE_AA)
        else:
            sheet[y + LABEL_HEIGHT:y + cell_h, x:x + cell_w] = np.concatenate(shots, axis=1)
        cv2.putText(sheet, setting_name, (x + 6, y + LABEL_HEIGHT - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1,
                    cv2.LINE_AA)
    return sheet


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, PerturbationGalleryConfig, argv)
    from sam2act_ms.utils.image import encode_png
    from sam2act_ms.utils.io import write_bytes_atomic

    sheet = contact_sheet(render_settings(config.tasks[0], config.seeds, config.size), config.size, len(config.seeds))
    write_bytes_atomic(config.out, encode_png(sheet, compression=9))
    print(f"wrote {config.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Draw docs/training_heatmaps.png from a finished `make reproduce` task run: for a few replay transitions, the
stage-1 network's coarse views with its predicted heatmap (red) and the target pixel (green) — the trainer's
tensorboard image — and one stage-2 window's last step with the memory-conditioned heatmap.

    python scripts/make_training_pictures.py [run=runs/memorybench/ReopenDrawer-v1]
        [replay=data/memorybench/replay/ReopenDrawer-v1] [out=docs/training_heatmaps.png]
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sam2act_ms.utils.cli import MissingInputError, at_least, check_output_file, parse_command, setting

PROG = "scripts/make_training_pictures.py"
CHECKPOINTS = ("stage1/checkpoints/last.pt", "stage2/checkpoints/last.pt")
"""The run's checkpoints the picture is drawn from."""


@dataclass
class TrainingPicturesConfig:
    run: str = setting("runs/memorybench/ReopenDrawer-v1", help="a task run's folder: holds stage1/ and stage2/")
    replay: str = setting("data/memorybench/replay/ReopenDrawer-v1", help="the run's built replay")
    samples: int = setting(3, help="stage-1 transitions pictured, one row each")
    out: str = setting("docs/training_heatmaps.png", help="the PNG written")

    def check(self) -> None:
        for checkpoint in CHECKPOINTS:
            if not (Path(self.run) / checkpoint).is_file():
                raise MissingInputError(f"run={self.run!r} holds no {checkpoint}; train the task first "
                                        "(make reproduce)")
        if not Path(self.replay).is_dir():
            raise MissingInputError(f"replay={self.replay!r}: no such folder")
        at_least("samples", self.samples, 1)
        check_output_file(self.out, "out")


def _labelled(image, label: str, scale: int = 3) -> np.ndarray:
    """(H, W, 3) float image in [0, 1] (a tensor) -> (22 + scale * H, scale * W, 3) uint8 with ``label`` above."""
    import cv2

    rgb = (image.numpy() * 255).round().astype(np.uint8)
    rgb = cv2.resize(rgb, (rgb.shape[1] * scale, rgb.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
    header = np.full((22, rgb.shape[1], 3), 255, np.uint8)
    cv2.putText(header, label, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([header, rgb])


def training_picture(config: TrainingPicturesConfig) -> np.ndarray:
    """The picture's rows stacked: one per stage-1 sample, then the stage-2 window's last step."""
    import torch

    from sam2act_ms.data.replay_buffers import KeyframeReplay
    from sam2act_ms.models.checkpoint import load_policy
    from trainer.batch import model_batch, window_batch
    from trainer.config import AugmentConfig
    from trainer.stage1_loop import heatmap_image
    from trainer.stage2_loop import memory_heatmap_image

    no_augment = AugmentConfig(enabled=False)
    torch.manual_seed(0)
    replay = KeyframeReplay(config.replay)
    cpu = torch.device("cpu")
    rows = []
    policy, info = load_policy(Path(config.run) / CHECKPOINTS[0], cpu)
    sample = replay.transition_buffer(config.samples, torch.Generator().manual_seed(0)).sample()
    batch = model_batch(sample, replay.instructions, policy.instructions, policy.cfg, no_augment, None, cpu)
    for i in range(config.samples):
        one = batch[i:i + 1]
        task = replay.env_ids[int(sample["task"][i])]
        rows.append(_labelled(heatmap_image(policy, one), f"stage 1 (step {info['step']}): {task}, keyframe "
                                                          f"{int(sample['keyframe'][i])}; top / front / side"))
    plus, info = load_policy(Path(config.run) / CHECKPOINTS[1], cpu)
    window = min(plus.memory.cfg.default_window, min(replay.chain_lengths()))
    sample = replay.window_buffer(window, 1, torch.Generator().manual_seed(0)).sample()
    batch = window_batch(sample, 1, replay.instructions, plus.policy.instructions, plus.policy.cfg, no_augment,
                         None, cpu)
    task = replay.env_ids[int(sample["task"][0])]
    rows.append(_labelled(memory_heatmap_image(plus, batch), f"stage 2 (step {info['step']}): {task}, step {window} "
                                                             f"of a window, with memory"))
    return np.concatenate(rows)


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, TrainingPicturesConfig, argv)
    from sam2act_ms.utils.image import encode_png
    from sam2act_ms.utils.io import write_bytes_atomic

    write_bytes_atomic(config.out, encode_png(training_picture(config)))
    print(f"wrote {config.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

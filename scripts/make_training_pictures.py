"""Draw docs/training_heatmaps.png from a finished `make reproduce` task run: for a few replay transitions, the stage-1 network's
coarse views with its predicted heatmap (red) and the target pixel (green) — the trainer's tensorboard image —
and one stage-2 window's last step with the memory-conditioned heatmap.

    python scripts/make_training_pictures.py [--run runs/memorybench/ReopenDrawer-v1]
        [--replay data/memorybench/replay/ReopenDrawer-v1] [--out docs/training_heatmaps.png]
"""
from __future__ import annotations

import argparse

import cv2
import numpy as np
import torch

from sam2act_ms.models.checkpoint import load_policy
from sam2act_ms.data.replay_buffers import KeyframeReplay
from sam2act_ms.utils.image import encode_png
from sam2act_ms.utils.io import write_bytes_atomic
from trainer.batch import model_batch, window_batch
from trainer.config import AugmentConfig
from trainer.stage1 import heatmap_image
from trainer.stage2 import memory_heatmap_image

NO_AUGMENT = AugmentConfig(enabled=False)


def _labelled(image: torch.Tensor, label: str, scale: int = 3) -> np.ndarray:
    rgb = (image.numpy() * 255).round().astype(np.uint8)
    rgb = cv2.resize(rgb, (rgb.shape[1] * scale, rgb.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
    header = np.full((22, rgb.shape[1], 3), 255, np.uint8)
    cv2.putText(header, label, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([header, rgb])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", default="runs/memorybench/ReopenDrawer-v1", help="holds stage1/ and stage2/")
    parser.add_argument("--replay", default="data/memorybench/replay/ReopenDrawer-v1")
    parser.add_argument("--samples", type=int, default=3)
    parser.add_argument("--out", default="docs/training_heatmaps.png")
    args = parser.parse_args()
    torch.manual_seed(0)
    replay = KeyframeReplay(args.replay)
    cpu = torch.device("cpu")
    rows = []
    policy, info = load_policy(f"{args.run}/stage1/checkpoints/last.pt", cpu)
    sample = replay.transition_buffer(args.samples, torch.Generator().manual_seed(0)).sample()
    batch = model_batch(sample, replay.instructions, policy.instructions, policy.cfg, NO_AUGMENT, None, cpu)
    for i in range(args.samples):
        one = batch[i:i + 1]
        task = replay.env_ids[int(sample["task"][i])]
        rows.append(_labelled(heatmap_image(policy, one), f"stage 1 (step {info['step']}): {task}, keyframe "
                                                          f"{int(sample['keyframe'][i])}; top / front / side"))
    plus, info = load_policy(f"{args.run}/stage2/checkpoints/last.pt", cpu)
    window = plus.memory.cfg.default_window
    window = min(window, min(replay.chain_lengths()))
    sample = replay.window_buffer(window, 1, torch.Generator().manual_seed(0)).sample()
    batch = window_batch(sample, 1, replay.instructions, plus.policy.instructions, plus.policy.cfg, NO_AUGMENT,
                         None, cpu)
    task = replay.env_ids[int(sample["task"][0])]
    rows.append(_labelled(memory_heatmap_image(plus, batch), f"stage 2 (step {info['step']}): {task}, step {window} "
                                                             f"of a window, with memory"))
    write_bytes_atomic(args.out, encode_png(np.concatenate(rows)))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

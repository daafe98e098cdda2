"""Stage 2: SAM2Act+ memory fine-tune of the coarse branch on windows of consecutive keyframes.

    python -m trainer.stage2 --config configs/train/stage2_cpu.yaml [key=value ...]
    torchrun --nproc_per_node=8 -m trainer.stage2 --config configs/train/stage2.yaml

Starts from a stage-1 checkpoint (``init``), freezes the SAM2 encoder (LoRA included), the coarse MVT and the whole
fine branch, and trains the memory encoder, memory attention and the coarse upsampler: each window is unrolled in
order from an empty bank with gradients through the memories; the loss is the coarse-heatmap CE. Steps count from 0
in its own run.dir (never from the stage-1 step). Resumes like stage 1.
"""
from __future__ import annotations

import sys

from trainer.cli import cli
from trainer.config import Stage2Config


def main(argv: list[str] | None = None) -> int:
    return cli("trainer.stage2", __doc__, Stage2Config, "trainer.stage2_loop", argv)


if __name__ == "__main__":
    sys.exit(main())

"""Stage 1: train SAM2Act (coarse and fine branches, all heads) on single keyframe transitions.

    python -m trainer.stage1 --config configs/train/stage1_cpu.yaml [key=value ...]
    torchrun --nproc_per_node=8 -m trainer.stage1 --config configs/train/stage1.yaml

Resumes from <run.dir>/checkpoints/last.pt when it exists (same config; run.steps may grow), or from the newest
intact step_<n>.pt when last.pt is damaged. Ctrl-C finishes the step, checkpoints and stops. Writes
<run.dir>/{config.yaml, metrics.jsonl, summary.json, tensorboard/}.
"""
from __future__ import annotations

import sys

from trainer.cli import cli
from trainer.config import Stage1Config


def main(argv: list[str] | None = None) -> int:
    return cli("trainer.stage1", __doc__, Stage1Config, "trainer.stage1_loop", argv)


if __name__ == "__main__":
    sys.exit(main())

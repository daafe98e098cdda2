"""Publish a trained policy: its weights alone as safetensors, and a JSON beside it that rebuilds the network and
says where the weights came from.

    python -m eval.publish checkpoint=runs/memorybench/ReopenDrawer-v1/stage2/checkpoints/last.pt
                           out=results/weights/ReopenDrawer-v1/sam2act_plus.safetensors
                           [minutes.demos=9.8 minutes.train=52.0]

Writes ``<out>`` (the network's state dict: no optimizer, nothing that runs code when loaded) and ``<out stem>.json``
(``sam2act_ms.models.published``: SAM2Act or SAM2Act+, its full config, the step, the training config, the
commit it was trained with and the one it was published from, the demonstrator version of its demos, the sha256 of
``<out>``; ``"minutes": {"demos", "train"}`` when given: the wall minutes of the run that made them; ``"curves"``:
``{task: [[step, {metric: value}], ...]}``, the in-training open-loop metrics of the checkpoint's run,
``<run>/metrics.jsonl`` beside ``<run>/checkpoints/``, when it has them; so that a result measured later from the
weights can still say what training them cost and how each task learned), both atomically. ``python -m eval checkpoint=<out>`` and ``python -m eval.offline checkpoint=<out>``
evaluate the file directly.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, fields
from pathlib import Path

from sam2act_ms.utils.cli import (InputError, check_input_file, check_output_file, command_name, input_errors,
                                  parse_command, phase_minutes, setting)
from sam2act_ms.utils.provenance import code_state

PROG = "eval.publish"
WEIGHTS_SUFFIX = ".safetensors"  # sam2act_ms.models.published.SUFFIX, which imports torch


@dataclass
class TrainingMinutes:
    """Wall minutes of the run that made the weights (both, or none: not recorded)."""

    demos: float | None = setting(None, help="minutes generating its training demos")
    train: float | None = setting(None, help="minutes training")

    def recorded(self) -> dict[str, float] | None:
        """``{"demos": m, "train": m}``, None when neither is given; InputError when one is missing or not a finite
        number >= 0."""
        return phase_minutes("minutes", {f.name: getattr(self, f.name) for f in fields(self)})


@dataclass
class PublishConfig:
    checkpoint: str = setting(help="a trainer checkpoint (stage 1 or stage 2)")
    out: str = setting(help="the weights file to write, *.safetensors (its JSON goes beside)")
    minutes: TrainingMinutes = setting(factory=TrainingMinutes, help="the minutes its demos and training took")

    def check(self) -> None:
        check_input_file(self.checkpoint, "checkpoint")
        check_output_file(self.out, "out")
        if Path(self.out).suffix != WEIGHTS_SUFFIX:
            raise InputError(f"out={self.out!r}: published weights are written as *{WEIGHTS_SUFFIX}")
        self.minutes.recorded()


def publish(checkpoint: str | Path, out: str | Path, minutes: dict[str, float] | None = None) -> dict:
    """Write the published weights of ``checkpoint`` (a trainer checkpoint) to ``out`` (``*.safetensors``) -> their
    JSON record, with ``minutes`` (``{"demos", "train"}``) when given."""
    from sam2act_ms.models.checkpoint import load_checkpoint

    state = load_checkpoint(checkpoint)
    if "optimizer" not in state:
        raise InputError(f"{checkpoint} is already published weights; publish the trainer checkpoint they came from")
    return publish_state(state, out, minutes, training_curves(checkpoint, state.get("data", {}).get("tasks") or []))


def training_curves(checkpoint: str | Path, tasks: list[str]) -> dict[str, list[list]]:
    """{task: [[step, {metric: value}], ...]}: the in-training open-loop metrics (``eval/<task>/...``) of the run
    that wrote ``checkpoint`` (``<run>/checkpoints/<file>``: ``<run>/metrics.jsonl``), the tasks without any left
    out ({} for a run without validation demos)."""
    from eval.memorybench_rows import learning_curve

    metrics = Path(checkpoint).parent.parent / "metrics.jsonl"
    curves = {task: learning_curve(metrics, task) for task in tasks}
    return {task: points for task, points in curves.items() if points}


def publish_state(state: dict, out: str | Path, minutes: dict[str, float] | None = None,
                  curves: dict[str, list[list]] | None = None) -> dict:
    """``publish`` of a checkpoint record already loaded (``load_checkpoint``), with the ``minutes`` and
    ``curves`` to record (none: not recorded)."""
    from sam2act_ms.models.published import write_published

    provenance = {"code": {"training": state.get("code"), "publishing": code_state()},
                  "demonstrator_versions": state.get("data", {}).get("demonstrator_versions")}
    if minutes is not None:
        provenance["minutes"] = minutes
    if curves:
        provenance["curves"] = curves
    return write_published(state, out, provenance)


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, PublishConfig, argv)
    with input_errors(command_name(PROG)):
        record = publish(config.checkpoint, config.out, config.minutes.recorded())
    print(f"{config.out}: {record['network']} at step {record['step']}, sha256 {record['sha256']}; "
          f"record {Path(config.out).with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

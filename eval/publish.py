"""Publish a trained policy: its weights alone as safetensors, and a JSON beside it that rebuilds the network and
says where the weights came from.

    python -m eval.publish --checkpoint runs/memorybench/ReopenDrawer-v1/stage2/checkpoints/last.pt
                           --out results/weights/ReopenDrawer-v1/sam2act_plus.safetensors

Writes ``<out>`` (the network's state dict: no optimizer, nothing that runs code when loaded) and ``<out stem>.json``
(``sam2act_ms.models.published``: SAM2Act or SAM2Act+, its full config, the step, the training config, the
commit it was trained with and the one it was published from, the demonstrator version of its demos, the sha256 of
``<out>``), both atomically. ``python -m eval --checkpoint <out>`` and ``python -m eval.offline --checkpoint <out>``
evaluate the file directly.
"""
from __future__ import annotations

import sys
from pathlib import Path

from sam2act_ms.utils.cli import InputError, check_input_file, check_output_file, input_errors, make_parser
from sam2act_ms.utils.provenance import code_state


def publish(checkpoint: str | Path, out: str | Path) -> dict:
    """Write the published weights of ``checkpoint`` (a trainer checkpoint) to ``out`` (``*.safetensors``) -> their
    JSON record."""
    from sam2act_ms.models.checkpoint import load_checkpoint

    state = load_checkpoint(checkpoint)
    if "optimizer" not in state:
        raise InputError(f"{checkpoint} is already published weights; publish the trainer checkpoint they came from")
    return publish_state(state, out)


def publish_state(state: dict, out: str | Path) -> dict:
    """``publish`` of a checkpoint record already loaded (``load_checkpoint``)."""
    from sam2act_ms.models.published import write_published

    provenance = {"code": {"training": state.get("code"), "publishing": code_state()},
                  "demonstrator_versions": state.get("data", {}).get("demonstrator_versions")}
    return write_published(state, out, provenance)


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("eval.publish", __doc__)
    parser.add_argument("--checkpoint", required=True, help="a trainer checkpoint (stage 1 or stage 2)")
    parser.add_argument("--out", required=True, help="the weights file to write, *.safetensors (its JSON goes beside)")
    args = parser.parse_args(argv)
    with input_errors(parser):
        check_input_file(args.checkpoint, "--checkpoint")
        check_output_file(args.out, "--out")
        record = publish(args.checkpoint, args.out)
    print(f"{args.out}: {record['network']} at step {record['step']}, sha256 {record['sha256']}; "
          f"record {Path(args.out).with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

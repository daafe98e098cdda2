"""Reading the trainer's checkpoints: ``load_checkpoint`` (the raw record) and ``load_policy`` (a stage-1
checkpoint as SAM2Act, a stage-2 one as SAM2Act+, ready to act).

A checkpoint is a ``torch.save`` dict: ``stage`` (``stage1`` | ``stage2``), ``step``, ``model_config`` (the network's
config as a dict), ``model`` (its state dict), ``data`` (what its observations must look like: cameras, image
size, tasks, instructions) and the trainer's resume state (optimizer, schedule, RNG).
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import torch

from sam2act_ms.utils.cli import InputError, MissingInputError

if TYPE_CHECKING:
    from sam2act_ms.models.policy import SAM2ActPolicy
    from sam2act_ms.models.sam2act_plus import SAM2ActPlus

STAGES = ("stage1", "stage2")


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict:
    """The checkpoint record at ``path``; :class:`InputError` when it is not one (naming what is missing)."""
    path = Path(path)
    if not path.is_file():
        raise MissingInputError(f"checkpoint not found: {path}")
    try:
        state = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as e:  # noqa: BLE001 - torch raises several types for a damaged file
        raise InputError(f"{path} is not a readable checkpoint ({type(e).__name__}: {e})") from e
    missing = {"stage", "step", "model", "model_config"} - set(state) if isinstance(state, dict) else {"all"}
    if missing:
        raise InputError(f"{path} is not a sam2act-ms training checkpoint (missing {sorted(missing)})")
    if state["stage"] not in STAGES:
        raise InputError(f"{path}: unknown stage {state['stage']!r}; expected one of {list(STAGES)}")
    return state


def checkpoint_info(state: dict) -> dict:
    """``stage``, ``step``, ``saved_at`` and ``data`` of a checkpoint record (what evaluation reports and needs)."""
    info = {k: state[k] for k in ("stage", "step", "saved_at") if k in state}
    info["data"] = state.get("data", {})
    return info


def load_policy(path: str | Path, device: str | torch.device = "cpu") -> tuple["SAM2ActPolicy | SAM2ActPlus", dict]:
    """A stage-1 (SAM2Act) or stage-2 (SAM2Act+) checkpoint -> the policy in eval mode on ``device`` and
    :func:`checkpoint_info`."""
    from sam2act_ms.models.policy import SAM2ActPolicy
    from sam2act_ms.models.sam2act_plus import SAM2ActPlus

    state = load_checkpoint(path)
    cls = SAM2ActPolicy if state["stage"] == "stage1" else SAM2ActPlus
    return cls.from_state(state).to(device).eval(), checkpoint_info(state)

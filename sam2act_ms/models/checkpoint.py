"""Reading the trainer's checkpoints and published weights: ``load_checkpoint`` (the raw record) and
``load_policy`` (a stage-1 record as SAM2Act, a stage-2 one as SAM2Act+, ready to act: the one way to load a policy
from a file).

A checkpoint is a ``torch.save`` dict: ``format_version`` (``CHECKPOINT_FORMAT_VERSION``; a file of another
version is refused, naming how to make a new one), ``stage`` (``stage1`` | ``stage2``), ``step``, ``model_config`` (the network's
config as a dict), ``model`` (its state dict), ``data`` (what its observations must look like: cameras, image
size, tasks, instructions, the demos' ``demonstrator_versions``), ``code`` (the commit it was trained with) and the
trainer's resume state (optimizer, schedule, RNG). Published weights (``sam2act_ms.models.published``: a
safetensors file and its JSON) give the same record without the resume state.

A checkpoint must be a complete archive whose every record matches its CRC-32 (``torch.load`` does not check them,
so a flipped byte inside a tensor would otherwise load as a different weight). Loading never runs code from the
file: a checkpoint is unpickled with ``weights_only=True``, which admits tensors,
their storages and plain containers and numbers, and nothing else. That is all a trainer checkpoint holds (configs
are stored as dicts, RNG states as uint8 tensors, optimizer and schedule states as dicts of tensors and numbers), so
no global is allow-listed. A file that is neither is refused with an :class:`InputError` naming it.
"""
from __future__ import annotations

import pickle
import re
import warnings
import zipfile
from pathlib import Path

import torch

from sam2act_ms.utils.cli import InputError, MissingInputError, one_line
from sam2act_ms.utils.io import require_format_version

from .config import model_config_from_dict
from .policy import SAM2ActPolicy, build_policy
from .published import is_safetensors, read_published
from .sam2act_plus import SAM2ActPlus, build_sam2act_plus, plus_config_from_dict

STAGES = ("stage1", "stage2")
CHECKPOINT_FORMAT_VERSION = 1
"""The layout of a trainer checkpoint's record (the keys above and what they hold): raised when it changes."""
_REFUSED = re.compile(r"GLOBAL (\S+)|WeightsUnpickler error:\s*(.+)")  # what torch names


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict:
    """The checkpoint record at ``path`` (a trainer checkpoint or published weights); :class:`InputError` when it
    is neither (naming what is missing, or what the file would have run)."""
    path = Path(path)
    if not path.is_file():
        raise MissingInputError(f"checkpoint not found: {path}")
    if is_safetensors(path):
        return read_published(path, map_location)
    _check_archive(path)
    state = _unpickle(path, map_location)
    missing = {"stage", "step", "model", "model_config"} - set(state) if isinstance(state, dict) else {"all"}
    if missing:
        raise InputError(f"{path} is not a sam2act-ms training checkpoint (missing {sorted(missing)})")
    require_format_version(state, CHECKPOINT_FORMAT_VERSION, path,
                           f"train it again with `python -m trainer.{state['stage']}` (in a new run.dir)")
    if state["stage"] not in STAGES:
        raise InputError(f"{path}: unknown stage {state['stage']!r}; expected one of {list(STAGES)}")
    return state


def _check_archive(path: Path) -> None:
    """:class:`InputError` when ``path`` is not a complete zip archive (what ``torch.save`` writes) or one of its
    records fails its CRC-32 check. A bare pickle (protocol 2 or later) is left to the weights-only unpickler to
    refuse or read."""
    with path.open("rb") as f:
        if f.read(1) == b"\x80":
            return
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
    except Exception as e:  # noqa: BLE001 - a damaged archive raises several types (BadZipFile, EOFError, ...)
        raise InputError(f"{path} is not a complete checkpoint archive ({one_line(e)})") from e
    if bad is not None:
        raise InputError(f"{path} is damaged: its record {bad.split('/', 1)[-1]} fails its CRC-32 check")


def _unpickle(path: Path, map_location: str | torch.device) -> object:
    """``torch.load(weights_only=True)``; a pickle that needs any other object is refused before it is built."""
    try:
        with warnings.catch_warnings():  # torch warns about a pickle protocol it then refuses (or reads) anyway
            warnings.filterwarnings("ignore", "Detected pickle protocol", UserWarning)
            return torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as e:
        found = _REFUSED.search(str(e))
        why = str(e).splitlines()[0] if found is None else (
            f"loading it would call {found[1]}" if found[1] else f"not a weights-only pickle: {found[2].strip()}")
        raise InputError(f"{path} is not a readable checkpoint: neither safetensors nor a sam2act-ms training "
                         f"checkpoint ({why}; refused, nothing was run)") from e
    except Exception as e:  # noqa: BLE001 - torch raises several types for a damaged file
        raise InputError(f"{path} is not a readable checkpoint ({type(e).__name__}: {e})") from e


def checkpoint_info(state: dict) -> dict:
    """``stage``, ``step``, ``saved_at`` and ``data`` of a checkpoint record (what evaluation reports and needs)."""
    info = {k: state[k] for k in ("stage", "step", "saved_at") if k in state}
    info["data"] = state.get("data", {})
    return info


def load_policy(path: str | Path, device: str | torch.device = "cpu") -> tuple[SAM2ActPolicy | SAM2ActPlus, dict]:
    """A stage-1 (SAM2Act) or stage-2 (SAM2Act+) checkpoint or published weights -> the policy (a
    ``protocol.KeyframePolicy``) in eval mode on ``device`` and :func:`checkpoint_info`."""
    state = load_checkpoint(path)
    return policy_from_state(state).to(device).eval(), checkpoint_info(state)


def policy_from_state(state: dict) -> SAM2ActPolicy | SAM2ActPlus:
    """The network of a checkpoint record (:func:`load_checkpoint`), its weights loaded: SAM2Act for a ``stage1``
    record, SAM2Act+ for a ``stage2`` one."""
    if state["stage"] == "stage1":
        network = build_policy(model_config_from_dict(state["model_config"]))
    else:
        network = build_sam2act_plus(plus_config_from_dict(state["model_config"]))
    network.load_state_dict(state["model"])
    return network

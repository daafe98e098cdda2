"""Published weights: a policy's weights alone (no optimizer, no resume state) as a safetensors file, and beside it
a JSON of the same stem that says which network they fill and where they came from::

    results/weights/ReopenDrawer-v1/sam2act_plus.safetensors   the state dict (name -> tensor), nothing executable
    results/weights/ReopenDrawer-v1/sam2act_plus.json          {"format", "network" (SAM2Act | SAM2Act+), "stage",
        "step", "sha256" (of the .safetensors file), "model_config" (the network's full config), "data" (what its
        observations must look like), "training_config", "train_seconds", "saved_at" (of the source checkpoint),
        "code" ({"training": {"commit", "dirty"} | None, "publishing": {...}}), "demonstrator_versions"}

``read_published`` checks the sha256 before it reads a tensor and returns the same record ``load_checkpoint`` does
for a trainer checkpoint (``stage``, ``step``, ``model_config``, ``model``, ``data``, ``saved_at``), so every loader
takes either file.
"""
from __future__ import annotations

import hashlib
import struct
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save

from sam2act_ms.utils.cli import InputError, MissingInputError
from sam2act_ms.utils.io import read_json, require_format_version, sha256_file, write_bytes_atomic, write_json_atomic

FORMAT = "sam2act-ms published weights"
FORMAT_VERSION = 1
SUFFIX = ".safetensors"
NETWORKS = {"stage1": "SAM2Act", "stage2": "SAM2Act+"}
RECORD_KEYS = ("stage", "step", "model_config", "data", "saved_at")


def record_path(weights: str | Path) -> Path:
    """The JSON beside ``weights`` (same stem)."""
    return Path(weights).with_suffix(".json")


def is_safetensors(path: str | Path) -> bool:
    """Whether ``path`` starts like a safetensors file: an 8-byte little-endian header length, then a JSON object
    that fits in the file."""
    path = Path(path)
    with path.open("rb") as f:
        head = f.read(9)
    if len(head) < 9:
        return False
    (length,) = struct.unpack("<Q", head[:8])
    return head[8:9] == b"{" and 8 + length <= path.stat().st_size


def write_published(state: dict, out: str | Path, provenance: dict) -> dict:
    """Write ``state["model"]`` (a checkpoint record's state dict) to ``out`` (``*.safetensors``) and its JSON
    beside it, both atomically, the weights first (a JSON never names weights that are not there) -> the JSON.
    ``provenance``: the ``code``, ``demonstrator_versions`` (and any other keys) to record with it."""
    out = Path(out)
    if out.suffix != SUFFIX:
        raise InputError(f"{out}: published weights are written as *{SUFFIX}")
    tensors = {name: t.detach().cpu().contiguous() for name, t in state["model"].items()}
    # One metadata key: safetensors orders several at random from call to call, and the file's sha256 names it.
    blob = save(tensors, metadata={"format": f"{FORMAT}: {NETWORKS[state['stage']]}"})
    record = {"format": FORMAT, "format_version": FORMAT_VERSION, "network": NETWORKS[state["stage"]],
              "stage": state["stage"], "step": state["step"], "sha256": hashlib.sha256(blob).hexdigest(),
              "model_config": state["model_config"], "data": state.get("data", {}),
              "training_config": state.get("config"), "train_seconds": state.get("train_seconds"),
              "saved_at": state.get("saved_at"), **provenance}
    write_bytes_atomic(out, blob)
    write_json_atomic(record_path(out), record)
    return record


def check_published(path: str | Path) -> dict:
    """The JSON beside the published weights ``path``, checked: its format, its network against its stage, and the
    sha256 of ``path`` against the one it records. :class:`InputError` naming the file otherwise."""
    path, json_path = Path(path), record_path(path)
    if not json_path.is_file():
        raise MissingInputError(f"{path}: its record {json_path.name} is missing; published weights are read with "
                                "the JSON that python -m eval.publish writes beside them")
    record = read_json(json_path)
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise InputError(f"{json_path} is not the record of sam2act-ms published weights (format != {FORMAT!r})")
    require_format_version(record, FORMAT_VERSION, json_path,
                           "publish the trainer checkpoint again with `python -m eval.publish`")
    if record.get("network") != NETWORKS.get(record.get("stage")):
        raise InputError(f"{json_path}: network {record.get('network')!r} does not go with stage "
                         f"{record.get('stage')!r}; expected one of {NETWORKS}")
    actual = sha256_file(path)
    if actual != record.get("sha256"):
        raise InputError(f"{path}: sha256 {actual} differs from {record.get('sha256')} recorded in {json_path.name}; "
                         "the file is not the one published (damaged or replaced): refused")
    return record


def read_published(path: str | Path, map_location: str | torch.device = "cpu") -> dict:
    """Published weights -> the checkpoint record they fill (``stage``, ``step``, ``model_config``, ``model``,
    ``data``, ``saved_at``), after :func:`check_published`'s checks."""
    record = check_published(path)
    try:
        model = load_file(str(path), device=str(map_location))
    except SafetensorError as e:
        raise InputError(f"{path} is not a readable safetensors file ({e})") from e
    return {**{key: record.get(key) for key in RECORD_KEYS}, "model": model}


__all__ = ["FORMAT", "NETWORKS", "SUFFIX", "check_published", "is_safetensors", "read_published", "record_path",
           "write_published"]

"""Damaging a checkpoint file in place, as a crash, a disk or a transfer would, for the tests of the loaders."""
from __future__ import annotations

import random
import struct
import zipfile
from pathlib import Path

import torch

from sam2act_ms.models.checkpoint import load_checkpoint


def damage(path: Path, how: str) -> None:
    """Damage the checkpoint at ``path`` in place: ``truncated`` (its first half), ``empty`` (zero bytes),
    ``random`` (as many random bytes), ``flipped`` (one byte of a tensor inverted: it still loads) or ``missing
    keys`` (an intact weights-only checkpoint without the optimizer state)."""
    data = path.read_bytes()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "random":
        path.write_bytes(random.Random(path.name).randbytes(len(data)))
    elif how == "flipped":  # in the largest tensor's bytes (not in a header's alignment padding, which no one reads)
        with zipfile.ZipFile(path) as archive:
            record = max(archive.infolist(), key=lambda info: info.file_size)
        name_length, extra_length = struct.unpack("<HH", data[record.header_offset + 26:record.header_offset + 30])
        at = record.header_offset + 30 + name_length + extra_length + record.file_size // 2
        path.write_bytes(data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1:])
    elif how == "missing keys":
        state = load_checkpoint(path)
        del state["optimizer"]
        torch.save(state, path)
    else:
        raise ValueError(how)

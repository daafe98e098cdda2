"""The one rule that turns a command's ``device`` setting (auto, cpu, cuda) into a torch device."""
from __future__ import annotations

from typing import TYPE_CHECKING

from sam2act_ms.utils.cli import InputError

if TYPE_CHECKING:
    import torch

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(device: str, what: str = "device", index: int | None = None) -> "torch.device":
    """``auto``: CUDA when a device is available, else the CPU; ``cpu``; ``cuda`` (InputError when no CUDA device is
    available). ``index``: the CUDA device's index (a distributed rank's local GPU); ``what`` names the setting in
    the error (``run.device``, ``device``). Raises :class:`InputError` for any other value."""
    import torch  # here, so that a command line can import this before it parses its arguments

    if device not in DEVICES:
        raise InputError(f"{what} must be auto, cpu or cuda, got {device!r}")
    if device == "cpu" or (device == "auto" and not torch.cuda.is_available()):
        return torch.device("cpu")
    if not torch.cuda.is_available():
        raise InputError(f"{what}=cuda: no CUDA device is available; use auto or cpu")
    return torch.device("cuda", index) if index is not None else torch.device("cuda")

"""What a closed-loop evaluation keeps on disk, and which of it a rerun reuses.

Under ``<out>/<setting>/`` (``setting_name``): per episode ``<task>/seed_<seed>.json`` (the committed record:
the checkpoint's identity and the episode's result), ``.mp4`` (its video) and ``.strip.png`` (its strip of the
task's gallery); per shard ``results_shard_K_of_N.json``. The records and the summaries carry
``format_version`` (``RESULTS_FORMAT_VERSION``): a record of another version is run again, a summary of another
version is refused by the tables that read it.
"""
from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import TYPE_CHECKING

from sam2act_ms.utils.io import sha256_file

if TYPE_CHECKING:
    from eval.rollout import EpisodeResult

log = logging.getLogger("eval")

RESULTS_FORMAT_VERSION = 1
"""``format_version`` of the evaluations' files: the episode records, ``results.json`` and
``results_shard_K_of_N.json`` of ``python -m eval``, ``offline.json`` of ``eval.offline``."""


def setting_name(perturbation: list[str] | None) -> str:
    """The folder of a perturbation setting: its factors joined by ``+``, ``none`` without one."""
    from tasks.perturbations.factors import NONE

    return "+".join(perturbation) if perturbation else NONE


def episode_record_path(out: Path, task: str, seed: int) -> Path:
    return out / task / f"seed_{seed:07d}.json"


def episode_video_path(out: Path, task: str, seed: int) -> Path:
    return out / task / f"seed_{seed:07d}.mp4"


def episode_strip_path(out: Path, task: str, seed: int) -> Path:
    """The episode's strip of the task's gallery (``eval.gallery.strip_picture``), written by whichever process
    ran it."""
    return out / task / f"seed_{seed:07d}.strip.png"


def shard_results_path(out: Path, shard: tuple[int, int]) -> Path:
    return out / f"results_shard_{shard[0]}_of_{shard[1]}.json"


def checkpoint_identity(checkpoint: str, info: dict) -> dict:
    """What a committed episode names its policy by (``load_done`` reuses only a record of the same one): the sha256
    of the checkpoint file with its stage, step and save time, so a record copied from another machine or folder
    counts; ``path`` ``"random"`` for the random-pose baseline."""
    from eval import baselines

    identity = {"stage": info["stage"], "step": info["step"], "saved_at": info.get("saved_at")}
    if checkpoint == baselines.NAME:
        return {"path": baselines.NAME, **identity}
    return {"sha256": sha256_file(checkpoint), **identity}


def load_done(path: Path, checkpoint_id: dict) -> EpisodeResult | None:
    """A committed episode of the same checkpoint, else None (then it is run again)."""
    from eval.rollout import EpisodeResult

    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
        if record.get("format_version") != RESULTS_FORMAT_VERSION:
            log.warning("%s is of format_version %r, this code writes %d: running the episode again", path,
                        record.get("format_version"), RESULTS_FORMAT_VERSION)
        elif record["checkpoint"] == checkpoint_id:
            return EpisodeResult(**record["result"])
    except (ValueError, KeyError, TypeError, AttributeError):
        log.warning("%s is unreadable: running the episode again", path)
    return None


def require_results_version(report: dict, path: Path) -> None:
    """Raise :class:`InputError` unless ``report`` (a ``results.json`` or ``offline.json`` read from ``path``) is of
    this code's ``RESULTS_FORMAT_VERSION``."""
    from sam2act_ms.utils.io import require_format_version

    command = "eval.offline" if path.name == "offline.json" else "eval"
    require_format_version(report, RESULTS_FORMAT_VERSION, path,
                           f"evaluate again into a new out (`python -m {command} checkpoint=... out=...`)")

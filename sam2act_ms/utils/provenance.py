"""Where a number came from: the code (git commit and whether the work tree differed from it) and the machine.

Standard library only; nothing here fails: outside a git checkout the commit and dirty flag are None.
"""
from __future__ import annotations

import functools
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def _git(*args: str) -> str | None:
    """``git -C <repo> <args>``'s stdout, or None when git is missing, fails or this is not a checkout."""
    try:
        done = subprocess.run(["git", "-C", str(REPO_ROOT), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def code_state() -> dict:
    """``{"commit": 40 hex digits | None, "dirty": bool | None}`` of the code this process runs. Read once, at the
    first call (the trainer makes it when a run starts), so later edits of the tree do not change the answer.
    ``dirty``: tracked files differ from the commit or files git does not ignore are untracked."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain")
    return {"commit": commit.strip() if commit else None, "dirty": None if status is None else bool(status.strip())}


def machine() -> dict:
    """``{"platform", "cpus", "python", "torch"}``: the OS and architecture, the CPUs this process may use, the
    Python and torch versions."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    try:
        torch_version = metadata.version("torch")
    except metadata.PackageNotFoundError:
        torch_version = None
    return {"platform": platform.platform(), "cpus": cpus, "python": platform.python_version(),
            "torch": torch_version}


def short_commit(code: dict | None) -> str:
    """``5fc47a7`` (``5fc47a7 (dirty)`` when the tree differed from it), or ``–`` when nothing was recorded."""
    if not code or not code.get("commit"):
        return "–"
    return code["commit"][:7] + (" (dirty)" if code.get("dirty") else "")

"""Where a number came from: the code (git commit and whether the work tree differed from it) and the machine.

Standard library only; nothing here fails: outside a git checkout the commit and dirty flag are None.
"""
from __future__ import annotations

import ast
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


def _code_text(source: bytes | None, path: str) -> str | None:
    """What counts as a file's code: a Python file's syntax tree without its docstrings (comments, docstrings and
    layout do not change a number), any other file's bytes; None for a file that is absent (or not Python)."""
    if source is None or not path.endswith(".py"):
        return None if source is None else source.decode("latin-1")
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return source.decode("latin-1")
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(body, list) and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


def changed_code(commit: str, paths: tuple[str, ...]) -> list[str] | None:
    """The files under ``paths`` (relative to the repository) whose code (``_code_text``) differs between
    ``commit`` and the work tree, added and deleted ones included, sorted; None when that cannot be told (no git,
    or ``commit`` is not in this checkout's history, as in a shallow clone)."""
    if _git("cat-file", "-e", f"{commit}^{{commit}}") is None:
        return None
    listed = _git("diff", "--name-only", "--no-renames", commit, "--", *paths)
    untracked = _git("ls-files", "--others", "--exclude-standard", "--", *paths)
    if listed is None or untracked is None:
        return None
    changed = []
    for path in sorted(set(listed.split()) | set(untracked.split())):
        try:
            then = subprocess.run(["git", "-C", str(REPO_ROOT), "show", f"{commit}:{path}"], capture_output=True,
                                  timeout=30)
        except (OSError, subprocess.SubprocessError):
            return None
        now = REPO_ROOT / path
        if (_code_text(then.stdout if then.returncode == 0 else None, path)
                != _code_text(now.read_bytes() if now.is_file() else None, path)):
            changed.append(path)
    return changed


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

"""Which code made a demo: a digest of the source files a task's demonstrations depend on. An episode recorded
under another digest came from other code, and ``tasks.generate`` makes it again instead of reusing it."""
from __future__ import annotations

import hashlib
import inspect
from pathlib import Path

from mani_skill.utils.registration import REGISTERED_ENVS

from tasks.solvers.registry import get_demonstrator

REPO_ROOT = Path(__file__).resolve().parents[2]
DEMO_CODE = ("tasks/planner.py", "tasks/recording/recorder.py", "sam2act_ms/data/keyframes.py")
"""Code every demo depends on besides its task and demonstrator: how the arm moves, what is recorded, and how
keyframes are found (they are stored in the episode)."""


def demonstrator_version(task: str, perturbed: bool = False) -> str:
    """A digest (16 hex digits) of the source of the code that makes a demo of ``task``: its demonstrator, its
    env class and the bases of ours it inherits, ``DEMO_CODE`` and, if ``perturbed``, tasks/perturbations."""
    files = {REPO_ROOT / f for f in DEMO_CODE}
    files.add(Path(inspect.getsourcefile(get_demonstrator(task))).resolve())
    files.update(Path(inspect.getsourcefile(c)).resolve() for c in REGISTERED_ENVS[task].cls.__mro__
                 if c.__module__.split(".")[0] in ("tasks", "sam2act_ms"))
    if perturbed:
        files.update((REPO_ROOT / "tasks" / "perturbations").glob("*.py"))
    digest = hashlib.sha256()
    for path in sorted(files):
        name = str(path.relative_to(REPO_ROOT)) if path.is_relative_to(REPO_ROOT) else path.name
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]

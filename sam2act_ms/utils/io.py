"""Atomic file writes (a crash or Ctrl-C never leaves a partial file under the final name), and the format-version
check of the files the project reads back."""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

from sam2act_ms.utils.cli import InputError


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is fsynced and renamed onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    # mkstemp creates the file 0600; give the final file the usual permissions (0666 less the umask).
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_json_atomic(path: str | Path, data: Any) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def sha256_file(path: str | Path) -> str:
    """The hex sha256 of the file at ``path``, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_json(path: str | Path) -> Any:
    """The JSON value in file ``path``; :class:`InputError` when it is not text or not valid JSON."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except UnicodeDecodeError as e:
        raise InputError(f"{path} is not a JSON file (not text: {e.reason})") from e
    except json.JSONDecodeError as e:
        raise InputError(f"{path} is not valid JSON ({e})") from e


def require_format_version(record: Any, expected: int, where: str | Path, remake: str) -> None:
    """Raise :class:`InputError` unless ``record`` (a dict read back from ``where``) has ``format_version``
    ``expected``: a reader never guesses at another version; ``remake`` says how to make the file anew."""
    found = record.get("format_version") if isinstance(record, dict) else None
    if found != expected:
        raise InputError(f"{where} is of format_version {found!r}; this code reads {expected}: {remake}")


def write_figure_png(fig: Any, path: str | Path, dpi: int) -> None:
    """Lay out the matplotlib figure ``fig``, write it to ``path`` as a PNG at ``dpi``, atomically, and close it."""
    import io

    import matplotlib.pyplot as plt

    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def readme_with_table(path: Path, table_md: str, markers: tuple[str, str]) -> str:
    """The text of ``path`` with the lines between its two ``markers`` lines (e.g. a README's generated table)
    replaced by ``table_md``; :class:`InputError` unless each marker is there once, on a line of its own, the start
    before the end."""
    from sam2act_ms.utils.cli import check_input_file

    lines = check_input_file(path, "readme").read_text().splitlines(keepends=True)
    found = [[i for i, line in enumerate(lines) if line.strip() == marker] for marker in markers]
    if [len(f) for f in found] != [1, 1] or found[0][0] > found[1][0]:
        raise InputError(f"readme={str(path)!r}: needs the line {markers[0]} and, below it, the line "
                         f"{markers[1]}, once each, around the table; found {[len(f) for f in found]}")
    start, end = found[0][0], found[1][0]
    return "".join(lines[:start + 1]) + table_md + "".join(lines[end:])

"""What the project's command lines share: help that shows every default, and bad input as one line.

Each ``python -m ...`` command checks its own input (config, paths, names, ranges, types) before the heavy work
and reports a problem by raising :class:`InputError`; ``main`` runs inside :func:`input_errors`, which turns that
exception (and only that, plus the types a command names) into one line on stderr, ``<prog>: error: <message>``,
and exit status 2, as argparse does for a bad argument. Any other exception is a bug and keeps its traceback.

This module imports only the standard library, so a command can build its parser and answer ``--help`` before
it imports torch, ManiSkill or the models.
"""
from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Iterator


class InputError(ValueError):
    """Bad input to a command (a config value, path, name, range or type). The message names the value and what
    is allowed; a command line prints it as one line and exits with status 2."""


class MissingInputError(InputError, FileNotFoundError):
    """An input file or folder that does not exist (also a ``FileNotFoundError``)."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Keeps the layout of the description and epilog; appends ``(default: ...)`` to each option's help unless the
    help already says its default (options whose default is None say what None means in their help)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.required or action.default in (None, argparse.SUPPRESS) or "default" in text.lower():
            return text
        return super()._get_help_string(action)


def make_parser(prog: str, doc: str | None) -> argparse.ArgumentParser:
    """An ``ArgumentParser`` named ``python -m <prog>``: the first paragraph of ``doc`` (the module docstring) is
    the description, the rest the epilog, so each is printed once."""
    head, _, rest = (doc or "").strip().partition("\n\n")
    return argparse.ArgumentParser(prog=f"python -m {prog}", description=head, epilog=rest or None,
                                   formatter_class=HelpFormatter)


@contextlib.contextmanager
def input_errors(parser: argparse.ArgumentParser | str, *also: type[BaseException]) -> Iterator[None]:
    """Inside: an :class:`InputError` (or one of ``also``) ends the command with one line on stderr and status 2.
    ``parser``: the command's parser, or its name (``python -m ...``) where it has no argparse parser."""
    try:
        yield
    except (InputError, *also) as e:
        prog = parser if isinstance(parser, str) else parser.prog
        sys.stderr.write(f"{prog}: error: {one_line(e)}\n")
        raise SystemExit(2) from None


def one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def _int_at_least(minimum: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


positive_int = _int_at_least(1)
"""argparse ``type=``: an integer >= 1."""
non_negative_int = _int_at_least(0)
"""argparse ``type=``: an integer >= 0."""


SHARD_FORM = "K/N with 0 <= K < N (K the 0-based shard index, N the number of shards), e.g. 0/4"


def shard_spec(text: str) -> tuple[int, int]:
    """argparse ``type=``: ``"K/N"`` -> ``(K, N)``, shard K of N, 0-based (``"0/2"`` and ``"1/2"`` are the two
    halves; the tasks of a SLURM array ``--array=0-7`` pass ``$SLURM_ARRAY_TASK_ID/8``)."""
    index, slash, count = text.partition("/")
    try:
        k, n = int(index), int(count)
    except ValueError:
        k, n = -1, 0
    if not slash or not 0 <= k < n:
        raise argparse.ArgumentTypeError(f"expected {SHARD_FORM}, got {text!r}")
    return k, n


shard_spec.__name__ = "K/N"


def shard_seeds(seed_start: int, count: int, shard: tuple[int, int] | None) -> range:
    """The seeds of shard ``(K, N)`` of ``seed_start .. seed_start + count - 1``: those whose index from
    ``seed_start`` is K modulo N (``shard`` None: all of them). The N shards together are the whole range, each
    seed in exactly one."""
    k, n = shard or (0, 1)
    return range(seed_start + k, seed_start + count, n)


def check_output_dir(path: str | Path, what: str) -> None:
    """Raise :class:`InputError` unless ``path`` is, or can be created as, a folder: neither it nor the nearest
    of its parents that exists is a regular file."""
    path = Path(path)
    blocker = _nearest_existing(path)
    if blocker is not None and not blocker.is_dir():
        where = "is a file" if blocker == path else f"is under {blocker}, a file"
        raise InputError(f"{what}={str(path)!r} {where}; name a folder")


def check_output_file(path: str | Path, what: str) -> None:
    """Raise :class:`InputError` unless ``path`` can be written as a file (not a folder, not under a file)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what}={str(path)!r} is a folder; name a file")
    blocker = _nearest_existing(path.parent)
    if blocker is not None and not blocker.is_dir():
        raise InputError(f"{what}={str(path)!r} is under {blocker}, a file, not a folder")


def _nearest_existing(path: Path) -> Path | None:
    return next((p for p in (path, *path.parents) if p.exists()), None)


def check_input_file(path: str | Path, what: str) -> Path:
    """``path`` when it is an existing regular file, else :class:`MissingInputError`."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what}={str(path)!r} is a folder; name a file")
    if not path.is_file():
        raise MissingInputError(f"{what}={str(path)!r}: no such file")
    return path

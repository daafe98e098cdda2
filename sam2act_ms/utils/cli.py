"""What the project's command lines share: one style, ``python -m <command> [--config FILE.yaml] [key=value ...]``,
help that lists every key with its default, and bad input as one line.

Each command's settings are a dataclass (fields made with :func:`setting`); :func:`parse_command` fills it from
an optional YAML file and ``key=value`` overrides, with the trainer's strict loader (:mod:`sam2act_ms.utils.config`),
and runs its ``check()``. The same names mean the same things in every command: ``tasks``, ``episodes``,
``seed_start``, ``out``, ``workers``, ``shard``, ``device``.

A command checks its input (config, paths, names, ranges, types) before the heavy work and reports a problem by
raising :class:`InputError`; :func:`input_errors` turns that exception (and only that, plus the types a command
names) into one line on stderr, ``python -m <command>: error: <message>``, and exit status 2. Any other exception is
a bug and keeps its traceback.

This module imports only the standard library (YAML and OmegaConf when a command line is parsed), so a command
answers ``--help`` and bad input before it imports torch, ManiSkill or the models.
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, TypeVar

T = TypeVar("T")


class InputError(ValueError):
    """Bad input to a command (a config value, path, name, range or type). The message names the value and what
    is allowed; a command line prints it as one line and exits with status 2."""


class MissingInputError(InputError, FileNotFoundError):
    """An input file or folder that does not exist (also a ``FileNotFoundError``)."""


REQUIRED = "???"
"""The default of a setting a command cannot run without (OmegaConf's mark for a mandatory value)."""


def setting(default: Any = REQUIRED, *, help: str, factory: Callable[[], Any] | None = None) -> Any:
    """A field of a command's config: its default (or ``factory`` for a list; none: required) and the line
    ``--help`` shows."""
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata={"help": help})
    return dataclasses.field(default=default, metadata={"help": help})


def parse_command(prog: str, doc: str | None, cls: type[T], argv: list[str] | None = None,
                  load: Callable[[str | None, list[str]], T] | None = None) -> T:
    """The one command-line style: ``python -m <prog> [--config FILE.yaml] [key=value ...]`` -> ``cls``.

    ``cls`` is the command's dataclass config; a YAML file fills it first, then each ``key.sub=value`` (the value
    read as YAML; a list as ``[a, b]`` or, for a list of strings, ``a,b``). Unknown keys, values of the wrong type
    and the config's own ``check()`` (ranges, names) end the command with one line on stderr and status 2.
    ``-h``/``--help`` prints ``doc``'s first paragraph, every key with its default and help, and the rest of
    ``doc``. Only the standard library, YAML and OmegaConf are imported, so help and bad input answer before a
    command imports torch or ManiSkill. ``load(config_path, overrides)`` replaces the YAML-and-overrides step
    (the trainer's, whose YAML is required and whose checks read the demos)."""
    from sam2act_ms.utils.config import apply_overrides, from_dict, keys_help, load_yaml, string_lists

    argv = sys.argv[1:] if argv is None else list(argv)
    name = command_name(prog)
    if "-h" in argv or "--help" in argv:
        head, _, rest = (doc or "").strip().partition("\n\n")
        print(f"usage: {name} [--config FILE.yaml] [key=value ...]\n\n{head}\n\n"
              f"settings (key=value, the default shown):\n{keys_help(cls)}" + (f"\n\n{rest}" if rest else ""))
        raise SystemExit(0)
    with input_errors(name):
        config_path, overrides = _split_argv(argv, cls)
        overrides = string_lists(cls, overrides)
        if load is not None:
            config = load(config_path, overrides)
        else:
            data = apply_overrides(load_yaml(config_path) if config_path else {}, overrides)
            config = from_dict(cls, data, "")
        check = getattr(config, "check", None)
        if check is not None:
            check()
    return config


def command_name(prog: str) -> str:
    """How a user runs ``prog``: ``python -m <module>``, or ``python <path>`` for a script (``scripts/x.py``)."""
    return f"python {prog}" if prog.endswith(".py") else f"python -m {prog}"


def _split_argv(argv: list[str], cls: type) -> tuple[str | None, list[str]]:
    config_path: str | None = None
    overrides: list[str] = []
    tokens = iter(argv)
    for token in tokens:
        if token == "--config":
            config_path = next(tokens, None)
            if config_path is None:
                raise InputError("--config needs the path of a YAML file")
        elif token.startswith("--config="):
            config_path = token.removeprefix("--config=")
        elif token.startswith("-"):
            key = token.lstrip("-").partition("=")[0].replace("-", "_")
            example = key if key in {f.name for f in dataclasses.fields(cls)} else dataclasses.fields(cls)[0].name
            raise InputError(f"{token!r} is not an option: settings are key=value (e.g. {example}=...); "
                             f"--help lists them")
        else:
            overrides.append(token)
    return config_path, overrides


@contextlib.contextmanager
def input_errors(prog: str, *also: type[BaseException]) -> Iterator[None]:
    """Inside: an :class:`InputError` (or one of ``also``) ends the command with one line on stderr and status 2.
    ``prog``: the command as a user types it (``python -m tasks.generate``)."""
    try:
        yield
    except (InputError, *also) as e:
        sys.stderr.write(f"{prog}: error: {one_line(e)}\n")
        raise SystemExit(2) from None


def one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def at_least(name: str, value: int | float | None, minimum: int | float) -> None:
    """Raise :class:`InputError` ``"<name> must be >= <minimum>, got <value>"`` unless ``value`` (None: unset, fine)
    is at least ``minimum``."""
    if value is not None and value < minimum:
        raise InputError(f"{name} must be >= {minimum}, got {value}")


def phase_minutes(prefix: str, given: dict[str, float | None]) -> dict[str, float] | None:
    """``given`` (phase -> minutes, None: not given) when every phase is given, each a finite number >= 0; None when
    none is; :class:`InputError` naming ``<prefix>.<phase>`` otherwise (some given, or a bad number)."""
    if all(m is None for m in given.values()):
        return None
    missing = [name for name, m in given.items() if m is None]
    if missing:
        names = [f"{prefix}.{name}" for name in given]
        raise InputError(f"{prefix} lacks {', '.join(missing)}; give each of {', '.join(names[:-1])} and "
                         f"{names[-1]}, or none")
    for name, m in given.items():
        at_least(f"{prefix}.{name}", m, 0)
        if not math.isfinite(m):
            raise InputError(f"{prefix}.{name}={m} is not a number of minutes")
    return dict(given)


def one_of(name: str, value: Any, allowed: Iterable[Any]) -> None:
    """Raise :class:`InputError` naming ``value`` and the allowed values unless ``value`` is one of them."""
    allowed = list(allowed)
    if value not in allowed:
        raise InputError(f"{name}={value!r} is not one of {allowed}")


def some_of(name: str, values: list[Any] | tuple[Any, ...], allowed: Iterable[Any]) -> None:
    """Raise :class:`InputError` unless ``values`` is a non-empty list of which each is one of ``allowed``."""
    allowed = list(allowed)
    if not values:
        raise InputError(f"{name} is empty: name at least one of {allowed}")
    for value in values:
        one_of(name, value, allowed)


SHARD_FORM = "K/N with 0 <= K < N (K the 0-based shard index, N the number of shards), e.g. 0/4"


def parse_shard(text: str | None, name: str = "shard") -> tuple[int, int] | None:
    """``"K/N"`` -> ``(K, N)``, shard K of N, 0-based (``"0/2"`` and ``"1/2"`` are the two halves; the tasks of a
    SLURM array ``--array=0-7`` pass ``shard=$SLURM_ARRAY_TASK_ID/8``); None -> None (every seed)."""
    if text is None:
        return None
    index, slash, count = str(text).partition("/")
    try:
        k, n = int(index), int(count)
    except ValueError:
        k, n = -1, 0
    if not slash or not 0 <= k < n:
        raise InputError(f"{name}={text!r}: expected {SHARD_FORM}")
    return k, n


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

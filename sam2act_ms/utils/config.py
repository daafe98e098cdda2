"""Typed configs: nested dataclasses as OmegaConf structured configs, filled from YAML (``base:`` inheritance and
dotted overrides through OmegaConf) with strict key and type checking.

Every pipeline has a dataclass config; YAML files in ``configs/`` fill it. Unknown keys are errors that
name the key and list the allowed ones, so a typo never silently falls back to a default, and every value is
checked against its field's type. Bad input raises ``InputError`` (a ``ValueError``; ``MissingInputError`` for a
missing file is also a ``FileNotFoundError``), which the command lines print as one line.
"""
from __future__ import annotations

import dataclasses
import json
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from sam2act_ms.utils.cli import InputError, MissingInputError

T = TypeVar("T")


def from_dict(cls: type[T], data: dict[str, Any] | None, path: str | None = None) -> T:
    """Build dataclass ``cls`` from a (nested) dict: ``data`` merged over ``cls``'s OmegaConf structured config,
    which rejects unknown keys and values of the wrong type; OmegaConf's errors become one-line ``InputError``s that
    name the key, the value and what it needs (unknown keys: the allowed ones). ``path`` prefixes the keys in the
    messages (None: the class name; "": the bare keys, as a command line spells them)."""
    from omegaconf import OmegaConf
    from omegaconf.errors import ConfigKeyError, MissingMandatoryValue, OmegaConfBaseException

    where = cls.__name__ if path is None else path
    try:
        built = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(cls), data or {}))
    except ConfigKeyError as e:
        parent, _, key = (e.full_key or "").rpartition(".")
        allowed = sorted(f.name for f in dataclasses.fields(e.object_type)) if dataclasses.is_dataclass(
            e.object_type) else []
        if not _join(where, parent):
            raise InputError(f"unknown setting {key!r}; allowed: {allowed}") from None
        raise InputError(f"unknown config key(s) [{key!r}] in {_join(where, parent)}; allowed: {allowed}") from None
    except MissingMandatoryValue as e:
        raise InputError(f"{_join(where, e.full_key)} is required (give {e.full_key}=...)") from None
    except OmegaConfBaseException as e:
        raise _value_error(cls, data or {}, e.full_key or "", where) from None
    raw = OmegaConf.to_container(data) if OmegaConf.is_config(data) else (data or {})
    _check_scalars(cls, raw, where)
    return _with_tuples(built, where)


def _check_scalars(tp: Any, value: Any, path: str) -> None:
    """What OmegaConf converts but a typo more likely means: a number for a bool or string field, a bool for a
    number field. Raises the same ``InputError`` as a value OmegaConf rejects."""
    base = _strip_optional(tp)
    if value is None:
        return
    if dataclasses.is_dataclass(base) and isinstance(value, dict):
        hints = typing.get_type_hints(base)
        for key, item in value.items():
            _check_scalars(hints.get(key, Any), item, _join(path, str(key)))
        return
    origin = typing.get_origin(base)
    if origin in (list, tuple) and isinstance(value, (list, tuple)):
        args = [a for a in typing.get_args(base) if a is not Ellipsis] or [Any]
        for i, item in enumerate(value):
            _check_scalars(args[min(i, len(args) - 1)], item, f"{path}[{i}]")
        return
    if origin is dict and isinstance(value, dict):
        item_tp = (typing.get_args(base) or (Any, Any))[1]
        for key, item in value.items():
            _check_scalars(item_tp, item, f"{path}.{key}")
        return
    wrong = ((base is bool and not isinstance(value, bool)) or (base is str and not isinstance(value, str))
             or (base in (int, float) and isinstance(value, bool)))
    if wrong:
        raise InputError(f"{path}={value!r} ({type(value).__name__}): expected {_expected(tp)}")


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if key and where else (key or where)


def _value_error(cls: type, data: dict[str, Any], full_key: str, where: str) -> InputError:
    """The error for the value at ``full_key`` (dotted, below ``cls``) that does not fit its field's type."""
    value: Any = data
    tp: Any = cls
    for part in full_key.split("."):
        value = value.get(part) if isinstance(value, dict) else None
        tp = _field_type(tp, part)
    shown = "null" if value is None else repr(value)
    return InputError(f"{_join(where, full_key)}={shown} ({type(value).__name__}): expected {_expected(tp)}")


def _field_type(tp: Any, name: str) -> Any:
    tp = _strip_optional(tp)
    if dataclasses.is_dataclass(tp):
        return typing.get_type_hints(tp).get(name, Any)
    if typing.get_origin(tp) is dict:
        return (typing.get_args(tp) or (Any, Any))[1]
    return Any


def _strip_optional(tp: Any) -> Any:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return args[0] if len(args) == 1 else tp
    return tp


def _expected(tp: Any) -> str:
    optional = typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in typing.get_args(tp)
    base = _strip_optional(tp)
    origin = typing.get_origin(base)
    if dataclasses.is_dataclass(base):
        text = f"a mapping of {base.__name__} keys"
    elif origin in (tuple, list):
        text = "a list"
    elif origin is dict:
        text = "a mapping"
    else:
        text = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}.get(base, str(base))
    return f"{text} or null" if optional else text


def _with_tuples(obj: Any, where: str) -> Any:
    """OmegaConf gives lists for tuple fields: make them tuples again (recursively), as the dataclasses declare; a
    fixed-length tuple given the wrong number of values is an ``InputError`` (OmegaConf does not check lengths)."""
    if not dataclasses.is_dataclass(obj):
        return obj
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        setattr(obj, f.name, _retuple(hints[f.name], getattr(obj, f.name), _join(where, f.name)))
    return obj


def _retuple(tp: Any, value: Any, path: str) -> Any:
    tp = _strip_optional(tp)
    if dataclasses.is_dataclass(value):
        return _with_tuples(value, path)
    origin = typing.get_origin(tp)
    if origin is tuple and isinstance(value, (list, tuple)):
        args = typing.get_args(tp)
        if args[-1:] == (Ellipsis,):
            args = args[:1] * len(value)
        elif args and len(args) != len(value):
            raise InputError(f"{path}={list(value)!r}: expected a list of {len(args)} values, got {len(value)}")
        return tuple(_retuple(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value))) if args \
            else tuple(value)
    if origin is list and isinstance(value, list):
        item = (typing.get_args(tp) or (Any,))[0]
        return [_retuple(item, v, f"{path}[{i}]") for i, v in enumerate(value)]
    if origin is dict and isinstance(value, dict):
        item = (typing.get_args(tp) or (Any, Any))[1]
        return {k: _retuple(item, v, f"{path}.{k}") for k, v in value.items()}
    return value


def keys_help(cls: type) -> str:
    """Every key of dataclass config ``cls`` (nested ones dotted) with its default as ``key=value`` would set it,
    one per line, each followed by its field's ``metadata["help"]`` where it has one (for ``--help``)."""
    import textwrap

    def flow(value: Any) -> str:
        if value is dataclasses.MISSING or value == "???":
            return "???  (required)"
        plain = json.loads(json.dumps(value, default=str))  # tuples as lists, paths as strings
        text = yaml.safe_dump(plain, default_flow_style=True, width=10_000).strip()
        return text.removesuffix("...").strip()

    def walk(tp: type, values: Any, prefix: str) -> list[str]:
        lines: list[str] = []
        hints = typing.get_type_hints(tp)
        for f in dataclasses.fields(tp):
            if values is not None:
                default = getattr(values, f.name)
            elif f.default_factory is not dataclasses.MISSING:
                default = f.default_factory()
            else:
                default = f.default
            sub = _strip_optional(hints[f.name])
            if dataclasses.is_dataclass(sub) and (default is dataclasses.MISSING or dataclasses.is_dataclass(default)):
                lines += walk(sub, None if default is dataclasses.MISSING else default, f"{prefix}{f.name}.")
                continue
            lines.append(f"  {prefix}{f.name}={flow(default)}")
            if f.metadata.get("help"):
                lines += textwrap.wrap(f.metadata["help"], 100, initial_indent=" " * 6, subsequent_indent=" " * 6)
        return lines

    return "\n".join(walk(cls, None, ""))


def to_dict(cfg: Any) -> dict[str, Any]:
    """Plain nested dict of a dataclass config (for YAML dumps and checkpoints)."""
    return dataclasses.asdict(cfg)


def load_yaml(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """A YAML mapping as a plain dict. A top-level ``base: other.yaml`` (relative to this file) is read first and
    this file's keys are merged over it (OmegaConf's merge: mappings key by key, everything else replaced), so a
    config extends another instead of copying it."""
    from omegaconf import OmegaConf

    path = Path(path)
    if not path.is_file():
        raise MissingInputError(f"config file not found: {path}")
    resolved = path.resolve()
    if resolved in _seen:
        raise InputError(f"config base cycle: {' -> '.join(map(str, _seen + (resolved,)))}")
    try:
        with path.open() as f:
            data = yaml.safe_load(f) or {}
    except yaml.YAMLError as e:
        raise InputError(f"config {path} is not valid YAML ({' '.join(str(e).split())})") from e
    if not isinstance(data, dict):
        raise InputError(f"config {path} must hold a mapping at top level, got {type(data).__name__}")
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise InputError(f"config {path}: base={base!r} must be the path of another YAML file")
    merged = OmegaConf.merge(load_yaml(resolved.parent / base, _seen + (resolved,)), data)
    return OmegaConf.to_container(merged)


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """``data`` with ``a.b.c=value`` overrides (values parsed as YAML, OmegaConf's dot-list) merged over it."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    for item in overrides:
        key, eq, _ = item.partition("=")
        if not eq or not all(key.split(".")):
            raise InputError(f"override {item!r} must look like key.sub=value")
    if not overrides:
        return data
    try:
        merged = OmegaConf.merge(OmegaConf.create(data), OmegaConf.from_dotlist(list(overrides)))
    except (OmegaConfBaseException, yaml.YAMLError) as e:
        raise InputError(f"overrides {list(overrides)}: {' '.join(str(e).split())}") from e
    return OmegaConf.to_container(merged)


def string_lists(cls: type, overrides: list[str]) -> list[str]:
    """``overrides`` with each ``key=a,b`` written ``key=[a, b]`` where ``key`` (dotted through nested configs) is a
    list-of-strings field of ``cls``, so a command line can name several tasks without brackets."""
    out = []
    for item in overrides:
        key, eq, value = item.partition("=")
        tp: Any = cls
        for part in key.split(".") if eq else ():
            tp = _field_type(tp, part)
        tp = _strip_optional(tp)
        listy = typing.get_origin(tp) in (list, tuple) and typing.get_args(tp)[:1] == (str,)
        if eq and listy and not value.lstrip().startswith("[") and value.strip() not in ("null", "~"):
            item = f"{key}=[{', '.join(v.strip() for v in value.split(','))}]"
        out.append(item)
    return out


def load_config(cls: type[T], path: str | Path, overrides: list[str] | None = None) -> T:
    """Read YAML ``path``, apply ``overrides``, and build ``cls``."""
    data = apply_overrides(load_yaml(path), overrides or [])
    return from_dict(cls, data, Path(path).stem)

"""Typed configs: nested dataclasses filled from YAML (``base:`` inheritance and dotted overrides through OmegaConf)
with strict key checking.

Every pipeline has a dataclass config; YAML files in ``configs/`` fill it. Unknown keys are errors that
name the key and list the allowed ones, so a typo never silently falls back to a default, and every value is
checked against its field's type. Bad input raises ``InputError`` (a ``ValueError``; ``MissingInputError`` for a
missing file is also a ``FileNotFoundError``), which the command lines print as one line.
"""
from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from sam2act_ms.utils.cli import InputError, MissingInputError

T = TypeVar("T")


def from_dict(cls: type[T], data: dict[str, Any] | None, path: str = "") -> T:
    """Build dataclass ``cls`` from a (nested) dict, rejecting unknown keys."""
    data = dict(data or {})
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        where = path or cls.__name__
        raise InputError(f"unknown config key(s) {unknown} in {where}; allowed: {sorted(fields)}")
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        kwargs[name] = _coerce(hints[name], value, f"{path}.{name}" if path else name)
    return cls(**kwargs)


def _coerce(tp: Any, value: Any, path: str) -> Any:
    """``value`` checked against the field type ``tp`` (ints become floats where a float is asked for, lists
    become tuples); a mismatch is an :class:`InputError` naming the key, the value and the type it needs."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(tp)
        if value is None and type(None) in options:
            return None
        args = [a for a in options if a is not type(None)]
        for i, arg in enumerate(args):
            try:
                return _coerce(arg, value, path)
            except InputError:
                if i == len(args) - 1:
                    raise
        return value
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if isinstance(value, dict):
            return from_dict(tp, value, path)
        raise _type_error(path, value, f"a mapping of {tp.__name__} keys")
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise _type_error(path, value, "a list")
        args = typing.get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise InputError(f"{path}={value!r}: expected a list of {len(args)} values, got {len(value)}")
            items = [_coerce(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value))]
        else:
            item = args[0] if args else Any
            items = [_coerce(item, v, f"{path}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise _type_error(path, value, "a mapping")
        key_tp, value_tp = typing.get_args(tp) or (Any, Any)
        return {_coerce(key_tp, k, f"{path} key"): _coerce(value_tp, v, f"{path}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise _type_error(path, value, "a number")
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise _type_error(path, value, "an integer")
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise _type_error(path, value, "true or false")
    if tp is str:
        if isinstance(value, str):
            return value
        raise _type_error(path, value, "a string (quote it)")
    return value


def _type_error(path: str, value: Any, expected: str) -> InputError:
    shown = "null" if value is None else repr(value)
    return InputError(f"{path}={shown} ({type(value).__name__}): expected {expected}")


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


def load_config(cls: type[T], path: str | Path, overrides: list[str] | None = None) -> T:
    """Read YAML ``path``, apply ``overrides``, and build ``cls``."""
    data = apply_overrides(load_yaml(path), overrides or [])
    return from_dict(cls, data, Path(path).stem)

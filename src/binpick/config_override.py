"""Override fields of a frozen dataclass config from ``dotted.key=value`` strings (what a command line passes).

Values are parsed with the field's own type (bool, int, float, str, tuples of
those); an unknown key lists the valid ones. Tuple-of-dataclass fields (e.g.
the cameras) are addressed by their ``name``: ``cameras.overhead.width=800``.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any

from binpick.errors import ConfigError, UnknownNameError


def apply_overrides(config: Any, assignments: list[str]) -> Any:
    """A copy of ``config`` with every ``key=value`` of ``assignments`` applied in order."""
    for a in assignments:
        if "=" not in a:
            raise ConfigError(f"override {a!r} must look like key=value, e.g. faults.slip_rate=0.05")
        key, value = a.split("=", 1)
        config = _set(config, key.strip().split("."), value.strip(), key.strip(), "")
    return config


def _set(obj: Any, path: list[str], value: str, full_key: str, prefix: str) -> Any:
    if not dataclasses.is_dataclass(obj):
        raise ConfigError(f"cannot set {full_key!r}: {type(obj).__name__} has no fields")
    fields = {f.name: f for f in dataclasses.fields(obj)}
    head = path[0]
    if head not in fields:
        raise UnknownNameError("config key", full_key, _keys(obj, prefix))
    current = getattr(obj, head)
    hints = typing.get_type_hints(type(obj))
    if len(path) == 1:
        return dataclasses.replace(obj, **{head: _parse(value, hints[head], full_key)})
    if isinstance(current, tuple) and current and dataclasses.is_dataclass(current[0]):
        names = [getattr(c, "name", str(i)) for i, c in enumerate(current)]
        if path[1] not in names:
            raise UnknownNameError(f"{head} entry", path[1], names)
        i = names.index(path[1])
        items = list(current)
        items[i] = _set(items[i], path[2:], value, full_key, f"{prefix}{head}.{path[1]}.")
        return dataclasses.replace(obj, **{head: tuple(items)})
    return dataclasses.replace(obj, **{head: _set(current, path[1:], value, full_key, f"{prefix}{head}.")})


def _parse(text: str, tp: Any, key: str) -> Any:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Union or origin is types.UnionType:
        if text.lower() in ("none", "null") and type(None) in args:
            return None
        tp = next(a for a in args if a is not type(None))
        origin, args = typing.get_origin(tp), typing.get_args(tp)
    try:
        if origin is tuple:
            parts = [p for p in text.strip("()[] ").split(",") if p.strip()]
            elem = [args[0]] * len(parts) if len(args) == 2 and args[1] is Ellipsis else list(args)
            if len(elem) != len(parts):
                raise ValueError(f"expected {len(elem)} comma-separated values")
            return tuple(_parse(p.strip(), t, key) for p, t in zip(parts, elem, strict=True))
        if tp is bool:
            if text.lower() in ("1", "true", "yes", "on"):
                return True
            if text.lower() in ("0", "false", "no", "off"):
                return False
            raise ValueError("expected true or false")
        if tp in (int, float, str):
            return tp(text)
        if origin is typing.Literal:
            if text not in [str(a) for a in args]:
                raise UnknownNameError(key, text, [str(a) for a in args])
            return next(a for a in args if str(a) == text)
    except ValueError as e:
        raise ConfigError(f"bad value {text!r} for {key}: {e}") from None
    raise ConfigError(f"{key} cannot be set from a key=value string (its type is {tp})")


def _keys(obj: Any, prefix: str = "") -> list[str]:
    out = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            out += _keys(v, f"{prefix}{f.name}.")
        elif isinstance(v, tuple) and v and dataclasses.is_dataclass(v[0]):
            out.append(f"{prefix}{f.name}.<name>.<field>")
        else:
            out.append(prefix + f.name)
    return out

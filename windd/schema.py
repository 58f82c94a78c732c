"""Typed loading of YAML mappings into frozen dataclasses, with errors that name the key.

A dataclass field's type drives conversion (float, int, bool, str, Literal, tuple[float, ...],
fixed-length tuples, nested dataclasses, ``X | None``); ``field(metadata=...)`` adds checks:
``min``/``max`` (inclusive), ``gt`` (exclusive lower bound), ``len_min``/``len_max`` for
tuples, and ``doc`` (the words used in "expected ..."). Unknown keys are refused.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from typing import Any, Literal, TypeVar, get_args, get_origin

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range.

    ``key`` is the full dotted path (``thrust.rpm.rpm_max``), ``expected`` what would be
    accepted, ``source`` the file it came from.
    """

    def __init__(self, key: str, expected: str, got: Any = dataclasses.MISSING,
                 source: str = ""):
        self.key, self.expected, self.got, self.source = key, expected, got, source
        super().__init__(self._text())

    def __reduce__(self):  # type: ignore[override]
        # rebuilt from __init__'s arguments (Exception would pickle the text alone)
        if self.got is dataclasses.MISSING:  # a sentinel that does not survive pickling
            return (functools.partial(type(self), source=self.source), (self.key, self.expected))
        return (type(self), (self.key, self.expected, self.got, self.source))

    def _text(self) -> str:
        where = f"{self.source}: " if self.source else ""
        if self.got is dataclasses.MISSING:
            return f"{where}{self.key}: {self.expected}"
        return f"{where}{self.key}: expected {self.expected}, got {self.got!r}"

    def with_source(self, source: str) -> ConfigError:
        """The same error, saying which file it came from."""
        return ConfigError(self.key, self.expected, self.got, source)


_NUM_WORDS = {float: "a number", int: "an integer"}


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _bounds_text(meta: dict[str, Any]) -> str:
    parts = []
    if "gt" in meta:
        parts.append(f"> {meta['gt']}")
    if "min" in meta:
        parts.append(f">= {meta['min']}")
    if "max" in meta:
        parts.append(f"<= {meta['max']}")
    return " and ".join(parts)


def _scalar(tp: type, value: Any, path: str, meta: dict[str, Any]) -> Any:
    doc = meta.get("doc")
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(path, doc or "true or false", value)
        return value
    if tp is str:
        if not isinstance(value, str) or (not value and not meta.get("empty_ok")):
            raise ConfigError(path, doc or "a non-empty string", value)
        return value
    if tp in (int, float):
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if tp is int and ok and not float(value).is_integer():
            ok = False
        words = _NUM_WORDS[tp]
        bounds = _bounds_text(meta)
        want = doc or (f"{words} {bounds}" if bounds else words)
        if not ok or not math.isfinite(float(value)):
            raise ConfigError(path, want, value)
        v = tp(value)
        if ("gt" in meta and not v > meta["gt"]) or ("min" in meta and v < meta["min"]) or (
            "max" in meta and v > meta["max"]
        ):
            raise ConfigError(path, want, value)
        return v
    raise TypeError(f"unsupported field type {tp!r} at {path}")


def convert(tp: Any, value: Any, path: str, meta: dict[str, Any] | None = None) -> Any:
    """Convert ``value`` to type ``tp`` or raise :class:`ConfigError` naming ``path``."""
    meta = meta or {}
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return convert(args[0], value, path, meta)
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices:
            raise ConfigError(path, meta.get("doc") or "one of " + ", ".join(map(str, choices)),
                              value)
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple):
            raise ConfigError(path, meta.get("doc") or "a list", value)
        if len(args) == 2 and args[1] is Ellipsis:
            lo, hi = meta.get("len_min", 0), meta.get("len_max", 1 << 30)
            if not lo <= len(value) <= hi:
                n = f"{lo}" if lo == hi else f"{lo} to {hi}"
                raise ConfigError(path, meta.get("doc") or f"a list of {n} values", value)
            item_meta = {k: v for k, v in meta.items() if k in ("min", "max", "gt")}
            return tuple(convert(args[0], v, _join(path, i), item_meta)
                         for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(path, meta.get("doc") or f"a list of {len(args)} values", value)
        item_meta = {k: v for k, v in meta.items() if k in ("min", "max", "gt")}
        return tuple(convert(a, v, _join(path, i), item_meta)
                     for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if dataclasses.is_dataclass(tp):
        return load(tp, value, path)
    return _scalar(tp, value, path, meta)


def load(cls: type[T], data: Any, path: str = "") -> T:
    """Build dataclass ``cls`` from mapping ``data``; errors name the dotted key path."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path or "(top level)", "a mapping of keys to values", data)
    hints = typing.get_type_hints(cls)
    fields = {
        f.name: f
        for f in dataclasses.fields(cls)  # type: ignore[arg-type]
        if f.init and not f.metadata.get("internal")
    }
    unknown = [k for k in data if k not in fields]
    if unknown:
        known = ", ".join(fields)
        raise ConfigError(_join(path, str(unknown[0])), f"not a known key (known: {known})")
    kwargs = {}
    for name, f in fields.items():
        sub = _join(path, name)
        if name in data:
            kwargs[name] = convert(hints[name], data[name], sub, dict(f.metadata))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            doc = f.metadata.get("doc") or "a value"
            raise ConfigError(sub, f"missing (expected {doc})")
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        check(path)
    return obj

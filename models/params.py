"""Typed, validated parameter records and their TOML loader.

Every parameter set is a frozen dataclass with SI units. Values are checked in ``__post_init__``;
a bad value raises :class:`ParameterError`, a ``ValueError`` whose message names the dotted field
and the value. The loader rejects unknown keys, so a misspelled name never passes silently.
"""
from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any


class ParameterError(ValueError):
    """A parameter has a bad value, or a parameter file has an unknown or missing key.

    ``field`` is the dotted name (``contact_wire.tension``), ``value`` the offending value.
    """

    def __init__(self, field: str, value: Any, reason: str):
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field} = {value!r}: {reason}")

    def within(self, prefix: str) -> ParameterError:
        """The same error with ``prefix.`` put before the field name."""
        return ParameterError(f"{prefix}.{self.field}" if self.field else prefix, self.value, self.reason)


# ---- checks used by the records' __post_init__ ---------------------------------------------------

#: the largest magnitude of an integer parameter (a count, an index): beyond, a mistake
MAX_INTEGER = 2**53


def short_value(value: Any) -> Any:
    """``value`` as a message shows it: an integer of many digits abbreviated."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_INTEGER:
        text = str(abs(value))
        return f"{'-' if value < 0 else ''}{text[:6]}… ({len(text)} digits)"
    return value


#: the longest name that becomes part of a file or folder name (a file system allows 255 bytes)
MAX_PATH_NAME = 100


def check_path_name(name: str, value: str) -> None:
    """A name that becomes part of a file or folder name (a preset's name in the results folder's):
    a string of 1 to :data:`MAX_PATH_NAME` characters with no path separator, no control character,
    not starting with a dot (no ``..``, nothing hidden) and not absolute."""
    if not isinstance(value, str):
        raise ParameterError(name, value, "must be a string")
    if not value or len(value.encode("utf-8")) > MAX_PATH_NAME:
        raise ParameterError(name, value[:40] + ("…" if len(value) > 40 else ""),
                             f"must be 1 to {MAX_PATH_NAME} bytes long (it names files and folders)")
    bad = [c for c in value if c in "/\\" or ord(c) < 32 or ord(c) == 127]
    if bad or value.startswith("."):
        raise ParameterError(name, value, "must not hold a path separator or a control character, nor start "
                                          "with a dot (it names files and folders)")


def check_finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ParameterError(name, value, "must be a finite number")
    try:
        finite = math.isfinite(value)
    except OverflowError:                       # an integer beyond any float
        finite = False
    if not finite:
        raise ParameterError(name, short_value(value), "must be a finite number")


def check_positive(name: str, value: float) -> None:
    check_finite(name, value)
    if value <= 0:
        raise ParameterError(name, value, "must be > 0")


def check_non_negative(name: str, value: float) -> None:
    check_finite(name, value)
    if value < 0:
        raise ParameterError(name, value, "must be >= 0")


def check_range(name: str, value: float, low: float, high: float) -> None:
    check_finite(name, value)
    if not low <= value <= high:
        raise ParameterError(name, value, f"must lie in [{low}, {high}]")


def check_plausible(name: str, value: float, low: float, high: float, unit: str) -> None:
    """A bound of what can be meant (not of the physics): outside [low, high] the value is a mistake."""
    check_finite(name, value)
    if not low <= value <= high:
        raise ParameterError(name, value, f"outside the plausible range {low:g}–{high:g} {unit}")


# ---- generic loader ------------------------------------------------------------------------------

def _convert(tp: Any, value: Any, name: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if isinstance(value, (list, tuple)):      # a list where the union has a list form
            inner = [a for a in inner if typing.get_origin(a) is tuple] or inner
        return _convert(inner[0], value, name)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ParameterError(name, value, "must be a table")
        return from_mapping(tp, value, name)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(name, value, "must be a number")
        try:
            return float(value)
        except OverflowError:
            raise ParameterError(name, short_value(value), "is too large for a number") from None
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(name, value, "must be an integer")
        if abs(value) > MAX_INTEGER:
            raise ParameterError(name, short_value(value), f"is too large (at most {MAX_INTEGER:.3g})")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ParameterError(name, value, "must be true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ParameterError(name, value, "must be a string")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ParameterError(name, value, "must be a list")
        return tuple(_convert(args[0], v, f"{name}[{i}]") for i, v in enumerate(value))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ParameterError(name, value, "must be a table")
        return {str(k): _convert(args[1], v, f"{name}.{k}") for k, v in value.items()}
    raise TypeError(f"unsupported parameter type {tp!r} for {name}")


def from_mapping(cls: type, data: Mapping[str, Any], prefix: str = "") -> Any:
    """Build dataclass ``cls`` from a mapping, rejecting unknown keys and converting types.

    Missing keys take the field's default; a missing key without default is an error.
    Nested dataclass fields are read from sub-tables.
    """
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    path = (prefix + ".") if prefix else ""
    for key in data:
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ParameterError(f"{path}{key}", data[key], f"unknown key (known: {known})")
    kwargs = {}
    for name, f in fields.items():
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], f"{path}{name}")
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ParameterError(f"{path}{name}", None, "is required")
    try:
        return cls(**kwargs)
    except ParameterError as err:
        raise (err.within(prefix) if prefix else err) from None


def to_mapping(record: Any) -> dict[str, Any]:
    """The inverse of :func:`from_mapping`: plain dicts, lists and numbers (None values dropped)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        if value is None:
            continue
        if dataclasses.is_dataclass(value):
            value = to_mapping(value)
        elif isinstance(value, tuple):
            value = [to_mapping(v) if dataclasses.is_dataclass(v) else v for v in value]
        elif isinstance(value, dict):
            value = dict(value)
        out[f.name] = value
    return out


def replace_path(record: Any, dotted: str, value: Any) -> Any:
    """``dataclasses.replace`` through a dotted path (``catenary.contact_wire.tension``).

    ``value`` is converted and validated like a value read from TOML.
    """
    head, _, rest = dotted.partition(".")
    names = {f.name for f in dataclasses.fields(record)}
    if head not in names:
        raise ParameterError(dotted, value, f"unknown parameter (known at this level: {', '.join(sorted(names))})")
    current = getattr(record, head)
    if rest:
        if not dataclasses.is_dataclass(current):
            raise ParameterError(dotted, value, f"{head} has no sub-parameters")
        try:
            new = replace_path(current, rest, value)
        except ParameterError as err:
            raise err.within(head) from None
    else:
        hints = typing.get_type_hints(type(record))
        new = _convert(hints[head], value, head)
    return dataclasses.replace(record, **{head: new})

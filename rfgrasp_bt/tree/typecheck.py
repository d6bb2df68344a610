"""Checking YAML literals against declared Python types, before anything runs.

Ports declare Python types (``str``, ``float``, ``list[float]``, ``TagEstimate``, ``typing.Any``,
``np.ndarray``); tree parameters declare one of :data:`PARAMETER_TYPES`. A literal in a tree file
can only be what YAML produces (str, int, float, bool, list, dict, None), so a port of a richer
type (``TagEstimate``) can only be bound to a ``{key}``. ``numpy`` arrays and tuples are built from
YAML lists.
"""

from __future__ import annotations

import types
import typing
from typing import Any

import numpy as np

__all__ = ["PARAMETER_TYPES", "describe_type", "literal_problem", "coerce_literal", "compatible"]

#: The types a tree parameter may declare, by the name written in YAML.
PARAMETER_TYPES: dict[str, Any] = {
    "str": str,
    "int": int,
    "float": float,
    "bool": bool,
    "list": list,
    "dict": dict,
    "any": Any,
}

_YAML_SCALARS = (str, int, float, bool, type(None))


def describe_type(t: Any) -> str:
    """A short, readable name: ``str``, ``list[float]``, ``TagEstimate | None``."""
    if t is Any:
        return "any"
    if t is type(None):
        return "None"
    origin = typing.get_origin(t)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(describe_type(a) for a in typing.get_args(t))
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in typing.get_args(t))
    if origin is not None:
        args = ", ".join(describe_type(a) for a in typing.get_args(t))
        return f"{getattr(origin, '__name__', str(origin))}[{args}]"
    return getattr(t, "__name__", str(t))


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def literal_problem(value: Any, t: Any) -> str | None:
    """Why ``value`` (parsed YAML) cannot be used where ``t`` is expected, or None when it can."""
    if t is Any or t is object:
        return None
    origin = typing.get_origin(t)
    args = typing.get_args(t)
    if origin in (typing.Union, types.UnionType):
        if any(literal_problem(value, a) is None for a in args):
            return None
        return f"expected {describe_type(t)}, got {_describe_value(value)}"
    if origin is typing.Literal:
        return None if value in args else f"expected one of {describe_type(t)}, got {value!r}"
    if t is float:
        return None if _is_number(value) else f"expected float, got {_describe_value(value)}"
    if t is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
        return None if ok else f"expected int, got {_describe_value(value)}"
    if t is bool or t is str or t is type(None):
        return None if type(value) is t else f"expected {describe_type(t)}, got {_describe_value(value)}"
    if t is np.ndarray:
        ok = isinstance(value, list) and _numeric_nested(value)
        return None if ok else f"expected a list of numbers (array), got {_describe_value(value)}"
    container = origin or t
    if container in (list, tuple, set, frozenset):
        if not isinstance(value, list):
            return f"expected {describe_type(t)}, got {_describe_value(value)}"
        if container is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                return f"expected {describe_type(t)} ({len(args)} items), got {len(value)} items"
            item_types = list(args)
        else:
            item_types = [args[0] if args else Any] * len(value)
        for index, (item, item_type) in enumerate(zip(value, item_types, strict=True)):
            problem = literal_problem(item, item_type)
            if problem is not None:
                return f"item {index}: {problem}"
        return None
    if container is dict:
        if not isinstance(value, dict):
            return f"expected {describe_type(t)}, got {_describe_value(value)}"
        key_type, value_type = args if len(args) == 2 else (Any, Any)
        for key, item in value.items():
            problem = literal_problem(key, key_type) or literal_problem(item, value_type)
            if problem is not None:
                return f"entry {key!r}: {problem}"
        return None
    return f"a {describe_type(t)} cannot be written in YAML: bind this port to a {{key}}"


def coerce_literal(value: Any, t: Any) -> Any:
    """Convert an accepted literal to the declared type (int to float, lists to arrays or tuples)."""
    if t is float and _is_number(value):
        return float(value)
    if t is np.ndarray and isinstance(value, list):
        return np.asarray(value, dtype=float)
    origin = typing.get_origin(t) or t
    if origin is tuple and isinstance(value, list):
        return tuple(value)
    if origin in (set, frozenset) and isinstance(value, list):
        return origin(value)
    return value


def compatible(provided: Any, expected: Any) -> bool:
    """Whether a value declared as ``provided`` may feed a port of type ``expected``.

    Conservative: only types that cannot hold a common value are incompatible. ``Any`` matches
    everything; a union matches when one member does; containers must agree on the container
    (``list`` / ``tuple`` / ``numpy.ndarray`` are all sequences) and, where both say, on the items.
    """
    if provided is Any or expected is Any or provided is object or expected is object:
        return True
    for side, other, flip in ((provided, expected, False), (expected, provided, True)):
        if typing.get_origin(side) in (typing.Union, types.UnionType):
            members = typing.get_args(side)
            return any(compatible(other, m) if flip else compatible(m, other) for m in members)
    provided_class, provided_args = _shape(provided)
    expected_class, expected_args = _shape(expected)
    if provided_class is None or expected_class is None:
        return True  # a typing construct this check does not model
    if provided_class in _SEQUENCES and expected_class in _SEQUENCES:
        if not (provided_args and expected_args) or np.ndarray in (provided_class, expected_class):
            return True
        return compatible(provided_args[0], expected_args[0])
    if provided_class is dict and expected_class is dict:
        if len(provided_args) != 2 or len(expected_args) != 2:
            return True
        return all(compatible(p, e) for p, e in zip(provided_args, expected_args, strict=True))
    if expected_class is float and provided_class is int:
        return True
    if provided_class is bool or expected_class is bool:
        return provided_class is expected_class
    return issubclass(provided_class, expected_class) or issubclass(expected_class, provided_class)


_SEQUENCES = (list, tuple, np.ndarray)


def _shape(t: Any) -> tuple[type | None, tuple[Any, ...]]:
    """The class a type annotation stands for and its item types (``list[float]`` -> list, (float,))."""
    origin = typing.get_origin(t)
    args = typing.get_args(t)
    if origin is typing.Literal:
        kinds = {type(a) for a in args}
        return (kinds.pop() if len(kinds) == 1 else None), ()
    if origin is tuple and args and args[-1] is Ellipsis:
        args = args[:1]
    elif origin is tuple and args:
        args = (typing.Union[args],) if len(set(args)) > 1 else args[:1]  # noqa: UP007 - built at run time
    cls = origin if origin is not None else t
    return (cls if isinstance(cls, type) else None), args


def _numeric_nested(value: Any) -> bool:
    if isinstance(value, list):
        return all(_numeric_nested(v) for v in value)
    return _is_number(value)


def _describe_value(value: Any) -> str:
    if isinstance(value, _YAML_SCALARS):
        name = "null" if value is None else type(value).__name__
        return f"{name} {value!r}" if value is not None else name
    return "list" if isinstance(value, list) else "mapping" if isinstance(value, dict) else type(value).__name__

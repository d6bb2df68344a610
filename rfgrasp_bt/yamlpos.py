"""Safe YAML loading that remembers where every mapping, key and value came from.

Trees, scenarios and evaluation suites are validated after loading, and each problem must point at
its ``line:col``. :func:`load` uses ``yaml.SafeLoader`` (no tags that construct Python objects)
and returns :class:`LocatedDict` / :class:`LocatedList`, which behave as plain ``dict`` / ``list``
and also carry 1-based positions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import InputError, Problem

__all__ = ["Location", "LocatedDict", "LocatedList", "load", "load_text", "location_of"]

Location = tuple[int, int]  # (line, col), 1-based


class LocatedDict(dict):  # type: ignore[type-arg]
    """A mapping with the position of itself, of each key and of each value."""

    loc: Location = (1, 1)
    key_loc: dict[Any, Location]
    value_loc: dict[Any, Location]

    def where(self, key: Any) -> Location:
        """Position of ``key``'s value (or of the mapping when the key is absent)."""
        return self.value_loc.get(key, self.loc)

    def where_key(self, key: Any) -> Location:
        return self.key_loc.get(key, self.loc)


class LocatedList(list):  # type: ignore[type-arg]
    loc: Location = (1, 1)
    item_loc: list[Location]

    def where(self, index: int) -> Location:
        return self.item_loc[index] if 0 <= index < len(self.item_loc) else self.loc


def _pos(node: yaml.Node) -> Location:
    return (node.start_mark.line + 1, node.start_mark.column + 1)


class _Loader(yaml.SafeLoader):
    pass


def _construct_mapping(loader: _Loader, node: yaml.MappingNode) -> LocatedDict:
    loader.flatten_mapping(node)
    result = LocatedDict()
    result.loc = _pos(node)
    result.key_loc = {}
    result.value_loc = {}
    seen: dict[Any, Location] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in seen:
            raise yaml.MarkedYAMLError(
                problem=f"duplicate key '{key}' (first at line {seen[key][0]})",
                problem_mark=key_node.start_mark,
            )
        seen[key] = _pos(key_node)
        result[key] = loader.construct_object(value_node, deep=True)
        result.key_loc[key] = _pos(key_node)
        result.value_loc[key] = _pos(value_node)
    return result


def _construct_sequence(loader: _Loader, node: yaml.SequenceNode) -> LocatedList:
    result = LocatedList(loader.construct_object(child, deep=True) for child in node.value)
    result.loc = _pos(node)
    result.item_loc = [_pos(child) for child in node.value]
    return result


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def load_text(text: str, path: str = "<string>") -> Any:
    """Parse YAML text; a syntax error becomes an :class:`InputError` at its position."""
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        message = " ".join(part for part in (exc.context, exc.problem) if part)
        raise InputError(Problem(path, line, col, f"YAML syntax: {message}")) from None
    except yaml.YAMLError as exc:
        raise InputError(Problem(path, 1, 1, f"YAML syntax: {exc}")) from None


def load(path: str | Path) -> Any:
    """Read and parse a YAML file; a missing file is an :class:`InputError` too."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(Problem(str(path), 1, 1, f"cannot read file: {exc.strerror}")) from None
    return load_text(text, str(path))


def location_of(container: Any, key: Any) -> Location:
    """Position of ``container[key]`` for located containers, (1, 1) otherwise."""
    if isinstance(container, LocatedDict | LocatedList):
        return container.where(key)
    return (1, 1)

"""Safe YAML loading that remembers where every mapping, key and value came from.

Trees, scenarios and evaluation suites are validated after loading, and each problem must point at
its ``line:col``. :func:`load` uses ``yaml.SafeLoader`` (no tags that construct Python objects)
and returns :class:`LocatedDict` / :class:`LocatedList`, which behave as plain ``dict`` / ``list``
and also carry 1-based positions.

Hostile input is refused before it is built: a file over :data:`MAX_FILE_BYTES`, text that is not
UTF-8, and aliases (``&a`` / ``*a``) whose expansion would exceed :data:`MAX_EXPANDED_NODES` nodes
(a "billion laughs" bomb: a few hundred bytes that expand to millions of nodes) are each an
:class:`InputError` at their ``path:line:col``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import InputError, Problem

__all__ = [
    "MAX_EXPANDED_NODES",
    "MAX_FILE_BYTES",
    "Location",
    "LocatedDict",
    "LocatedList",
    "load",
    "load_text",
    "read_text",
    "location_of",
]

#: the largest file :func:`load` reads (trees, scenarios and suites are a few KiB)
MAX_FILE_BYTES = 1 << 20
#: the most nodes (scalars, lists, mappings) a document may hold once every alias is expanded
MAX_EXPANDED_NODES = 10_000
#: the deepest nesting of lists and mappings (the YAML composer recurses)
MAX_DEPTH = 100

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
    """A safe loader that records aliases and nesting depth while composing, to bound expansion."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.aliases: list[tuple[yaml.Mark, yaml.Node]] = []
        self.depth = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            node = super().compose_node(parent, index)
            self.aliases.append((mark, node))
            return node
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise yaml.MarkedYAMLError(
                problem=f"nested deeper than {MAX_DEPTH} levels", problem_mark=self.peek_event().start_mark
            )
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


def _expanded_sizes(root: yaml.Node) -> dict[int, int]:
    """Nodes in each collection once aliases are expanded, memoized by node (linear in the file)."""
    sizes: dict[int, int] = {}
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        if id(node) in sizes:
            continue
        if isinstance(node, yaml.ScalarNode):
            sizes[id(node)] = 1
            continue
        children = [c for pair in node.value for c in pair] if isinstance(node, yaml.MappingNode) else node.value
        if children_done:
            sizes[id(node)] = 1 + sum(sizes[id(c)] for c in children)
        else:
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in sizes)
    return sizes


def _check_expansion(loader: _Loader, root: yaml.Node, path: str) -> None:
    if not loader.aliases:
        return
    sizes = _expanded_sizes(root)
    if sizes[id(root)] <= MAX_EXPANDED_NODES:
        return
    mark, node = max(loader.aliases, key=lambda alias: sizes[id(alias[1])])
    message = (
        f"YAML aliases expand this document past {MAX_EXPANDED_NODES} nodes (this alias alone is "
        f"{sizes[id(node)]} nodes); write the values out instead of nesting aliases"
    )
    raise InputError(Problem(path, mark.line + 1, mark.column + 1, message))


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
    loader = _Loader(text)
    try:
        root = loader.get_single_node()
        if root is None:
            return None
        _check_expansion(loader, root, path)
        return loader.construct_document(root)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        message = " ".join(part for part in (exc.context, exc.problem) if part)
        if "'\\t'" in message:
            message += " (YAML indents with spaces, not tabs)"
        raise InputError(Problem(path, line, col, f"YAML syntax: {message}")) from None
    except yaml.YAMLError as exc:
        raise InputError(Problem(path, 1, 1, f"YAML syntax: {exc}")) from None
    finally:
        loader.dispose()


def load(path: str | Path) -> Any:
    """Read and parse a YAML file; a missing file is an :class:`InputError` too."""
    return load_text(read_text(path), str(path))


def read_text(path: str | Path) -> str:
    """A UTF-8 file of at most :data:`MAX_FILE_BYTES`; anything else is an :class:`InputError` at its position."""
    path = Path(path)
    try:
        with path.open("rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise InputError(Problem(str(path), 1, 1, f"cannot read file: {exc.strerror}")) from None
    if len(data) > MAX_FILE_BYTES:
        raise InputError(Problem(str(path), 1, 1, f"file is larger than {MAX_FILE_BYTES} bytes"))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        message = f"not UTF-8 text: byte 0x{data[exc.start]:02x} cannot be decoded (save the file as UTF-8)"
        raise InputError(Problem(str(path), line, col, message)) from None
    return text


def location_of(container: Any, key: Any) -> Location:
    """Position of ``container[key]`` for located containers, (1, 1) otherwise."""
    if isinstance(container, LocatedDict | LocatedList):
        return container.where(key)
    return (1, 1)

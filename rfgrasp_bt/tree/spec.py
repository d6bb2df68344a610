"""The validated form of a tree file: what the loader produces and the builder consumes.

Nothing here touches py_trees: a :class:`TreeDocument` is plain data (node types, bindings,
positions), so it can be validated, printed (``rfgrasp show``) and built many times.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..skill import REQUIRED, Skill

__all__ = ["Ref", "parse_ref", "looks_like_ref", "Source", "ParameterSpec", "NodeSpec", "TreeDocument"]

_REF = re.compile(r"^\{([A-Za-z_][A-Za-z0-9_]*)\}$")


@dataclass(frozen=True)
class Ref:
    """A ``"{key}"`` in a tree file: a blackboard entry of the file's own scope."""

    key: str

    def __str__(self) -> str:
        return "{" + self.key + "}"


def parse_ref(value: Any) -> Ref | None:
    """``"{key}"`` gives ``Ref("key")``; anything else (a literal) gives None."""
    if isinstance(value, str):
        match = _REF.match(value)
        if match:
            return Ref(match.group(1))
    return None


def looks_like_ref(value: Any) -> bool:
    """A string in braces that is not a valid reference (``"{ x}"``, ``"{a-b}"``): almost surely a typo."""
    return isinstance(value, str) and value.startswith("{") and value.endswith("}") and parse_ref(value) is None


@dataclass(frozen=True)
class Source:
    """Where something was written."""

    path: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col}"


@dataclass(frozen=True)
class ParameterSpec:
    """A tree parameter: an initial blackboard value, overridable with ``--set``."""

    name: str
    type: Any
    type_name: str
    default: Any = REQUIRED
    doc: str = ""
    source: Source | None = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


@dataclass
class NodeSpec:
    """One node: its type as written, canonical kind, display name, bound parameters, children."""

    type_name: str  # as written in YAML ("fallback", "locate_rfid")
    kind: str  # canonical ("selector", "skill", "subtree", ...)
    name: str
    params: dict[str, Any]  # literal (already coerced) or Ref
    children: list[NodeSpec] = field(default_factory=list)
    source: Source | None = None
    skill: type[Skill] | None = None
    subtree: TreeDocument | None = None


@dataclass
class TreeDocument:
    """A loaded, validated tree file."""

    path: Path
    name: str
    description: str
    scenario: str | None
    parameters: dict[str, ParameterSpec]
    root: NodeSpec
    #: parameters that nodes inside this file write (so a subtree's caller knows its outputs)
    written_parameters: set[str] = field(default_factory=set)
    #: where ``scenario:`` is written
    scenario_source: Source | None = None
    #: what the tree writes for its caller (``outputs:``): a subtree's caller binds them to its {key}s
    outputs: dict[str, ParameterSpec] = field(default_factory=dict)

    def scenario_folders(self) -> list[Path]:
        """Where a relative ``scenario:`` is looked up, in order, before the bundled scenarios."""
        return [self.path.parent, *self.path.parent.resolve().parents]

    def scenario_path(self) -> Path | None:
        """The default scenario: next to the tree file or in a folder above it, else a bundled scenario
        (by name or repository path, so an installed tree finds its scenario), else as written."""
        if not self.scenario:
            return None
        from .. import bundled

        return bundled.resolve(self.scenario, "scenario", tuple(self.scenario_folders())) or Path(self.scenario)

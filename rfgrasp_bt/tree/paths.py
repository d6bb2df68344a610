"""Naming a node of a built tree by where it sits: what run summaries and the tree view show."""

from __future__ import annotations

import py_trees

__all__ = ["node_path"]


def node_path(node: py_trees.behaviour.Behaviour) -> str:
    """The names from the root down to ``node``, joined by ``/``."""
    names = []
    current: py_trees.behaviour.Behaviour | None = node
    while current is not None:
        names.append(current.name)
        current = current.parent
    return "/".join(reversed(names))

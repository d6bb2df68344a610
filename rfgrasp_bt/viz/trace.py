"""``rfgrasp run --trace``: the tree with its statuses in the terminal, for users without a viewer."""

from __future__ import annotations

from typing import Any, TextIO

import py_trees

__all__ = ["StatusTrace"]


class StatusTrace:
    """Prints the tree (py_trees' display helpers, with statuses) after each tick in which a status changed."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        encoding = (getattr(stream, "encoding", None) or "").lower()
        self._render = py_trees.display.unicode_tree if encoding.startswith("utf") else py_trees.display.ascii_tree
        self._last: tuple[tuple[Any, str], ...] = ()

    def __call__(self, root: py_trees.behaviour.Behaviour, tick: int) -> None:
        statuses = tuple((node.id, node.status.value) for node in root.iterate())
        if statuses == self._last:
            return
        self._last = statuses
        self.stream.write(f"--- tick {tick}\n{self._render(root, show_status=True)}\n")
        self.stream.flush()

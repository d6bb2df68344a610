"""The behaviour tree in rerun: the graph, each node's status over time, feedback and blackboard logs.

Entities (all under ``tree/``):

- ``tree/graph/nodes``: one ``GraphNodes`` circle per node, filled with its status colour, and the
  ``GraphEdges``; ``tree/graph/labels``: the names, each just right of its circle. A legend row of
  the four statuses sits on top. The layout is an outline (:func:`outline_layout`): one row per node
  in depth-first order, indented by depth, so the panel grows by one text row per node where a
  top-down layout grows by a label's width per leaf. Trees of more than :data:`MAX_ROWS` nodes fold
  subtrees that are not running (:func:`collapsed_subtrees`; the label says ``[+k]`` hidden nodes).
- ``tree/status/<nn>_<name>``: a ``StateChange`` per node whenever its status changes, shown in a
  state timeline view, with a static ``StateConfiguration`` giving it the graph's palette.
- ``tree/feedback``: ``TextLog`` of feedback messages as they change (warnings on failure).
- ``tree/blackboard``: ``TextLog`` of blackboard writes (py_trees' activity stream), one line per
  changed value.
- ``tree/text``: the tree as text (``py_trees.display.unicode_tree``) whenever a status changes.

Only changes are logged; rerun shows the latest value at any time, so the recording is the same as
logging every tick, at a fraction of the size.
"""

from __future__ import annotations

import re
from typing import Any

import py_trees
import rerun as rr
from py_trees.blackboard import ActivityType, Blackboard
from py_trees.common import Status

from ..tree.paths import node_path
from .logger import RerunLogger

__all__ = ["TreeView", "STATUS_COLORS", "MAX_ROWS", "outline_layout", "collapsed_subtrees", "panel_bounds"]

STATUS_COLORS: dict[Status, tuple[int, int, int]] = {
    Status.INVALID: (110, 110, 118),
    Status.RUNNING: (240, 180, 40),
    Status.SUCCESS: (60, 180, 75),
    Status.FAILURE: (220, 50, 50),
}

_ROW = 26.0  # scene units per row: the graph view draws labels at ~12 units, so ~2 rows of text height
_INDENT = 30.0
_NODE_RADIUS = 8.0
_CHAR_WIDTH = 7.8  # the viewer's label font, measured on its screenshots
_LABEL_COLOR = (225, 225, 225)
_LEGEND_SPACING = 100.0
#: rows the tree panel shows legibly at 1600 x 1000; larger trees fold finished subtrees
MAX_ROWS = 20
_MAX_VALUE_TEXT = 160
_LOGGED_ACTIVITY = {t.value for t in (ActivityType.INITIALISED, ActivityType.WRITE, ActivityType.UNSET)}


def outline_layout(nodes: list[py_trees.behaviour.Behaviour]) -> list[tuple[float, float]]:
    """Positions of ``nodes`` (depth-first order): one row each, x indented by depth (like a file tree)."""
    return [(_depth(node) * _INDENT, row * _ROW) for row, node in enumerate(nodes)]


def panel_bounds() -> tuple[tuple[float, float], tuple[float, float]]:
    """(x range, y range) the tree panel shows: the legend and :data:`MAX_ROWS` rows, labels of ~45 characters."""
    return (-2 * _NODE_RADIUS, 6 * _INDENT + 45 * _CHAR_WIDTH), (-2.5 * _ROW, (MAX_ROWS - 0.5) * _ROW)


def label_position(x: float, y: float, label: str) -> tuple[float, float]:
    """Where a label's centre goes so that its text starts just right of a node circle at (x, y)."""
    return (x + _NODE_RADIUS + 4.0 + 0.5 * _CHAR_WIDTH * len(label), y)


def collapsed_subtrees(root: py_trees.behaviour.Behaviour, max_rows: int) -> set[Any]:
    """Ids of the composites to draw folded so that at most ``max_rows`` rows remain (when possible).

    Only subtrees that are not running fold, deepest first: the running branch stays open, and a
    tree that fits is drawn whole.
    """
    collapsed: set[Any] = set()
    candidates = [n for n in _preorder(root) if n.children and n is not root and n.status != Status.RUNNING]
    for node in sorted(candidates, key=lambda n: -_depth(n)):
        if len(_preorder(root, collapsed)) <= max_rows:
            break
        collapsed.add(node.id)
    return collapsed


class TreeView:
    """Logs one tree through a :class:`RerunLogger`; call :meth:`log_tick` after every tick."""

    def __init__(
        self,
        root: py_trees.behaviour.Behaviour,
        logger: RerunLogger,
        blackboard: dict[str, Any] | None = None,
        max_rows: int = MAX_ROWS,
    ) -> None:
        self.root = root
        self.logger = logger
        self.max_rows = max_rows
        self.nodes = _preorder(root)
        self.ids = {node.id: f"n{index}" for index, node in enumerate(self.nodes)}
        self.status_paths = {
            node.id: f"tree/status/{index:02d}_{_slug(node.name)}" for index, node in enumerate(self.nodes)
        }
        self.paths = {node.id: node_path(node) for node in self.nodes}
        self.last_status: dict[Any, Status | None] = {node.id: None for node in self.nodes}
        self.last_feedback: dict[Any, str] = {node.id: "" for node in self.nodes}
        self.last_values: dict[str, str] = {}
        #: the blackboard values written since the last tick (key, value), for other views
        self.written: list[tuple[str, Any]] = []
        self._shown: tuple[Any, ...] = ()
        self._collapsed: set[Any] = set()
        stream = Blackboard.activity_stream
        self._owns_activity_stream = stream is None
        if stream is None:
            Blackboard.enable_activity_stream(maximum_size=10_000)
        else:
            stream.clear()
        configuration = rr.StateConfiguration(
            values=[status.value for status in STATUS_COLORS], colors=list(STATUS_COLORS.values())
        )
        for path in self.status_paths.values():
            logger.log(path, configuration, static=True)
        for key, value in sorted((blackboard or {}).items()):
            self._log_value(key, value, "initial")
        self._log_graph()

    def log_tick(self, every_status: bool = False) -> None:
        """Log what changed in the last tick: statuses, feedback messages, blackboard writes.

        ``every_status`` logs each node's status even when unchanged: the runtime does so once more
        after the last tick, so that the final statuses span a tick in the status timeline.
        """
        changed = every_status
        for node in self.nodes:
            if node.status != self.last_status[node.id] or every_status:
                self.last_status[node.id] = node.status
                self.logger.log(self.status_paths[node.id], rr.StateChange(state=node.status.value))
                changed = True
            if node.feedback_message != self.last_feedback[node.id]:
                self.last_feedback[node.id] = node.feedback_message
                if node.feedback_message:
                    level = "WARN" if node.status == Status.FAILURE else "INFO"
                    text = f"{node.name}: {node.feedback_message}   [{self.paths[node.id]}]"
                    self.logger.log("tree/feedback", rr.TextLog(text, level=level))
        if changed:
            self._log_graph()
            text = py_trees.display.unicode_tree(self.root, show_status=True)
            self.logger.log("tree/text", rr.TextDocument(text))
        self._log_blackboard()

    def close(self) -> None:
        """Turn py_trees' activity stream off again if this view turned it on."""
        if self._owns_activity_stream:
            Blackboard.disable_activity_stream()
            self._owns_activity_stream = False

    def _log_graph(self) -> None:
        """The circles in status colours; the layout, labels and edges again only when a subtree (un)folded."""
        self._collapsed = collapsed_subtrees(self.root, self.max_rows)
        shown = _preorder(self.root, self._collapsed)
        positions = outline_layout(shown)
        statuses = list(STATUS_COLORS)
        legend = [(i * _LEGEND_SPACING, -1.5 * _ROW) for i in range(len(statuses))]
        self.logger.log(
            "tree/graph/nodes",
            rr.GraphNodes(
                [self.ids[node.id] for node in shown] + [f"legend_{status.value}" for status in statuses],
                positions=positions + legend,
                colors=[STATUS_COLORS[node.status] for node in shown] + [STATUS_COLORS[s] for s in statuses],
                radii=_NODE_RADIUS,
                show_labels=False,
            ),
        )
        if tuple(node.id for node in shown) == self._shown:
            return
        self._shown = tuple(node.id for node in shown)
        edges = [(self.ids[node.parent.id], self.ids[node.id]) for node in shown[1:] if node.parent is not None]
        self.logger.log("tree/graph/nodes", rr.GraphEdges(edges, graph_type="undirected"))
        labels = [self._label(node) for node in shown] + [status.value for status in statuses]
        self.logger.log(
            "tree/graph/labels",
            rr.GraphNodes(
                [f"label_{i}" for i in range(len(labels))],
                positions=[
                    label_position(x, y, label) for label, (x, y) in zip(labels, positions + legend, strict=True)
                ],
                labels=labels,
                colors=[_LABEL_COLOR] * len(labels),
                show_labels=True,
            ),
        )

    def _label(self, node: py_trees.behaviour.Behaviour) -> str:
        if node.id in self._collapsed:
            return f"{node.name} [+{len(_preorder(node)) - 1}]"
        return node.name

    def _log_blackboard(self) -> None:
        self.written = []
        stream = Blackboard.activity_stream
        if stream is None:
            return
        for item in stream.data:
            if item.activity_type in _LOGGED_ACTIVITY:
                self._log_value(item.key, item.current_value, item.client_name)
                self.written.append((item.key, item.current_value))
        stream.clear()

    def _log_value(self, key: str, value: Any, writer: str) -> None:
        text = _short_repr(value)
        if self.last_values.get(key) == text:
            return
        self.last_values[key] = text
        self.logger.log("tree/blackboard", rr.TextLog(f"{key} = {text}  ({writer})", level="DEBUG"))


def _depth(node: py_trees.behaviour.Behaviour) -> int:
    depth = 0
    while node.parent is not None:
        node, depth = node.parent, depth + 1
    return depth


def _preorder(
    root: py_trees.behaviour.Behaviour, collapsed: set[Any] | frozenset[Any] = frozenset()
) -> list[py_trees.behaviour.Behaviour]:
    """Depth-first order, not entering the subtrees whose ids are in ``collapsed``."""
    nodes = [root]
    if root.id not in collapsed:
        for child in root.children:
            nodes.extend(_preorder(child, collapsed))
    return nodes


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_") or "node"


def _short_repr(value: Any) -> str:
    text = repr(value).replace("\n", " ")
    return text if len(text) <= _MAX_VALUE_TEXT else text[: _MAX_VALUE_TEXT - 3] + "..."

"""The behaviour tree in rerun: the graph, each node's status over time, feedback and blackboard logs.

Entities (all under ``tree/``):

- ``tree/graph``: ``GraphNodes`` at fixed top-down positions (a tidy tree layout: leaves side by
  side, each parent centred over its children), coloured by status, and static ``GraphEdges``.
- ``tree/status/<nn>_<name>``: a ``StateChange`` per node whenever its status changes, shown in a
  state timeline view.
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
import rerun.blueprint as rrb
from py_trees.blackboard import ActivityType, Blackboard
from py_trees.common import Status

from ..runtime import node_path
from .logger import RerunLogger

__all__ = ["TreeView", "default_blueprint", "STATUS_COLORS", "tidy_layout"]

STATUS_COLORS: dict[Status, tuple[int, int, int]] = {
    Status.INVALID: (150, 150, 150),
    Status.RUNNING: (240, 180, 40),
    Status.SUCCESS: (60, 180, 75),
    Status.FAILURE: (220, 50, 50),
}

_X_SPACING = 140.0
_Y_SPACING = 90.0
_MAX_VALUE_TEXT = 160
_LOGGED_ACTIVITY = {t.value for t in (ActivityType.INITIALISED, ActivityType.WRITE, ActivityType.UNSET)}


def default_blueprint() -> rrb.Blueprint:
    """The default layout: the 3D workspace, the tree with its status timeline, logs, plots and images.

    Entity roots used across the project: ``world/`` (scene, robot, camera, RF), ``perception/``,
    ``plan/``, ``rfid/`` (3D); ``grasp/`` (height maps, Q maps: images); ``tree/`` (this module).
    """
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin="/",
                contents=["+ world/**", "+ perception/**", "+ plan/**", "+ rfid/**"],
                name="workspace",
            ),
            rrb.Vertical(
                rrb.GraphView(origin="tree/graph", name="behaviour tree"),
                rrb.StateTimelineView(origin="tree/status", name="node status"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.TextLogView(origin="tree/feedback", name="feedback"),
                rrb.TextLogView(origin="tree/blackboard", name="blackboard"),
                rrb.Tabs(
                    rrb.TimeSeriesView(origin="/", name="time series"),
                    rrb.Spatial2DView(origin="grasp", name="grasp maps"),
                    rrb.TextDocumentView(origin="tree/text", name="tree as text"),
                ),
            ),
            column_shares=[3, 3, 2],
        ),
        collapse_panels=True,
    )


def tidy_layout(root: py_trees.behaviour.Behaviour) -> dict[Any, tuple[float, float]]:
    """Top-down positions by node id: leaves in order along x, parents centred over their children."""
    positions: dict[Any, tuple[float, float]] = {}
    next_leaf = [0.0]

    def place(node: py_trees.behaviour.Behaviour, depth: int) -> float:
        if not node.children:
            x = next_leaf[0]
            next_leaf[0] += _X_SPACING
        else:
            xs = [place(child, depth + 1) for child in node.children]
            x = (xs[0] + xs[-1]) / 2.0
        positions[node.id] = (x, depth * _Y_SPACING)
        return x

    place(root, 0)
    return positions


class TreeView:
    """Logs one tree through a :class:`RerunLogger`; call :meth:`log_tick` after every tick."""

    def __init__(
        self, root: py_trees.behaviour.Behaviour, logger: RerunLogger, blackboard: dict[str, Any] | None = None
    ) -> None:
        self.root = root
        self.logger = logger
        self.nodes = _preorder(root)
        self.ids = {node.id: f"n{index}" for index, node in enumerate(self.nodes)}
        self.status_paths = {
            node.id: f"tree/status/{index:02d}_{_slug(node.name)}" for index, node in enumerate(self.nodes)
        }
        self.paths = {node.id: node_path(node) for node in self.nodes}
        layout = tidy_layout(root)
        self.positions = [layout[node.id] for node in self.nodes]
        self.labels = [f"{node.name}" for node in self.nodes]
        self.last_status: dict[Any, Status | None] = {node.id: None for node in self.nodes}
        self.last_feedback: dict[Any, str] = {node.id: "" for node in self.nodes}
        self.last_values: dict[str, str] = {}
        stream = Blackboard.activity_stream
        self._owns_activity_stream = stream is None
        if stream is None:
            Blackboard.enable_activity_stream(maximum_size=10_000)
        else:
            stream.clear()
        edges = [(self.ids[node.id], self.ids[child.id]) for node in self.nodes for child in node.children]
        logger.log("tree/graph", rr.GraphEdges(edges, graph_type="directed"), static=True)
        for key, value in sorted((blackboard or {}).items()):
            self._log_value(key, value, "initial")
        self._log_graph()

    def log_tick(self) -> None:
        """Log what changed in the last tick: statuses, feedback messages, blackboard writes."""
        changed = False
        for node in self.nodes:
            if node.status != self.last_status[node.id]:
                self.last_status[node.id] = node.status
                self.logger.log(self.status_paths[node.id], rr.StateChange(state=node.status.value))
                changed = True
            if node.feedback_message != self.last_feedback[node.id]:
                self.last_feedback[node.id] = node.feedback_message
                if node.feedback_message:
                    level = "WARN" if node.status == Status.FAILURE else "INFO"
                    text = f"{self.paths[node.id]}: {node.feedback_message}"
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
        colors = [STATUS_COLORS[node.status] for node in self.nodes]
        self.logger.log(
            "tree/graph",
            rr.GraphNodes(
                list(self.ids.values()), positions=self.positions, labels=self.labels, colors=colors, show_labels=True
            ),
        )

    def _log_blackboard(self) -> None:
        stream = Blackboard.activity_stream
        if stream is None:
            return
        for item in stream.data:
            if item.activity_type in _LOGGED_ACTIVITY:
                self._log_value(item.key, item.current_value, item.client_name)
        stream.clear()

    def _log_value(self, key: str, value: Any, writer: str) -> None:
        text = _short_repr(value)
        if self.last_values.get(key) == text:
            return
        self.last_values[key] = text
        self.logger.log("tree/blackboard", rr.TextLog(f"{key} = {text}  ({writer})", level="DEBUG"))


def _preorder(root: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    nodes = [root]
    for child in root.children:
        nodes.extend(_preorder(child))
    return nodes


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_") or "node"


def _short_repr(value: Any) -> str:
    text = repr(value).replace("\n", " ")
    return text if len(text) <= _MAX_VALUE_TEXT else text[: _MAX_VALUE_TEXT - 3] + "..."

"""Run a tree against a world: tick, step the world one control period, repeat until done or a limit.

:func:`run_tree` is the one entry point the CLI, the evaluation harness and the end-to-end tests
share. It is a plain function: it owns neither the world nor the logger (the caller closes them),
never prints, and returns a :class:`RunResult` whatever happens, Ctrl-C included.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import py_trees
from py_trees.common import Status

from .interfaces import World
from .registry import SkillRegistry
from .skill import SkillContext
from .tree import BuiltTree, TreeDocument, build_tree, load_tree
from .tree.behaviours import CompareEntries
from .tree.paths import node_path
from .viz.logger import NULL_LOGGER, RerunLogger

if TYPE_CHECKING:
    from .viz.run_view import RunView

__all__ = ["RunLimits", "NodeReport", "RunResult", "run_tree", "make_world", "WorldUnavailable"]


_CONDITION_TYPES = (
    py_trees.behaviours.CheckBlackboardVariableValue,
    py_trees.behaviours.CheckBlackboardVariableExists,
    CompareEntries,
)


@dataclass(frozen=True)
class RunLimits:
    """When to give up: any limit reached ends the run with status ``LIMIT``. None disables a limit."""

    max_ticks: int | None = 100_000
    max_sim_time: float | None = None
    max_wall_time: float | None = None


@dataclass(frozen=True)
class NodeReport:
    """A node of the tree (its path of names from the root) and its feedback message."""

    path: str
    type: str
    message: str


@dataclass
class RunResult:
    """How a run ended. ``status`` is SUCCESS, FAILURE, LIMIT or INTERRUPTED."""

    tree: str
    status: str
    ticks: int
    sim_time: float
    wall_time: float
    metrics: dict[str, float] = field(default_factory=dict)
    #: on FAILURE: the node that caused it in the last tick (see :func:`_failure_cause`)
    failure: NodeReport | None = None
    #: on LIMIT or INTERRUPTED: the deepest node that was running
    stopped_at: NodeReport | None = None
    #: on LIMIT: which limit
    limit: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    #: the final values of the tree's ``outputs:`` (those written)
    outputs: dict[str, Any] = field(default_factory=dict)

    @property
    def succeeded(self) -> bool:
        return self.status == "SUCCESS"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (parameters are shown with ``repr`` when JSON cannot hold them)."""
        data = asdict(self)
        for section in ("parameters", "outputs"):
            data[section] = {k: v if _json_plain(v) else repr(v) for k, v in getattr(self, section).items()}
        return data

    def summary(self) -> str:
        """The human-readable report ``rfgrasp run`` prints."""
        lines = [
            f"{self.tree}: {self.status}" + (f" ({self.limit})" if self.limit else ""),
            f"  ticks {self.ticks}, simulated time {self.sim_time:.2f} s, wall time {self.wall_time:.2f} s",
        ]
        for name, value in sorted(self.metrics.items()):
            lines.append(f"  {name}: {value:g}")
        for label, report in (("failed at", self.failure), ("stopped at", self.stopped_at)):
            if report is not None:
                lines.append(f"  {label}: {report.path} [{report.type}]")
                lines.append(f"    {report.message or '(no feedback message)'}")
        return "\n".join(lines)


class WorldUnavailable(RuntimeError):
    """The simulated world (``rfgrasp_bt.sim``) cannot be imported yet."""


def make_world(scenario_path: str | Path, seed: int = 0, logger: RerunLogger = NULL_LOGGER) -> World:
    """The simulated world for a scenario file (the CLI's ``run``; tests replace this function)."""
    try:
        from rfgrasp_bt.sim import load_world  # type: ignore[attr-defined]
    except ImportError as exc:
        raise WorldUnavailable(
            f"the simulated world is missing: rfgrasp_bt.sim.load_world cannot be imported ({exc}); "
            "it is built in the simulation issue"
        ) from exc
    world: World = load_world(scenario_path, seed=seed, logger=logger)
    return world


def run_tree(
    tree: str | Path | TreeDocument | BuiltTree,
    world: World,
    parameters: Mapping[str, Any] | None = None,
    limits: RunLimits = RunLimits(),  # noqa: B008 - frozen, shared default is safe
    logger: RerunLogger = NULL_LOGGER,
    registry: SkillRegistry | None = None,
    on_tick: Callable[[py_trees.behaviour.Behaviour, int], None] | None = None,
    step: Callable[[], None] | None = None,
    resources: Mapping[str, Any] | None = None,
) -> RunResult:
    """Tick ``tree`` against ``world`` until SUCCESS, FAILURE, a limit, or Ctrl-C.

    ``tree`` may be a path, a loaded document or a built tree; ``parameters`` override the
    tree's defaults (typed values). Bad files raise :class:`~rfgrasp_bt.errors.InputError` before
    anything runs. Each tick: ``tree.tick()``, then ``world.step()``, then the logger's time moves
    to the new tick and simulated time. py_trees' blackboard is process-global: run one tree at a
    time per process (the evaluation harness uses processes for parallel trials). ``on_tick(root,
    tick)`` is called after every tick (``rfgrasp run --trace`` prints the tree with it). ``step``
    replaces ``world.step`` between ticks and ``resources`` seed the skills' shared resources: the
    real-time runtime (:mod:`rfgrasp_bt.realtime`) paces ticks and offloads computations with them.
    """
    built = _built(tree, parameters, registry)
    context = SkillContext(world=world, logger=logger, resources=dict(resources or {}))
    built.reset_blackboard()
    snapshot = py_trees.visitors.SnapshotVisitor()
    built.tree.visitors.append(snapshot)
    logger.set_time(0, world.sim_time)
    view = _run_view(built, logger, context)
    start = time.perf_counter()
    try:
        built.tree.setup(context=context)
        advance = step or world.step
        status, limit, ticks = _tick_until_done(built, world, advance, limits, logger, view, start, on_tick)
        if view is not None:  # the last tick's statuses at a time of their own: the timeline shows them
            logger.set_time(ticks, world.sim_time)
            view.log_final()
        stopped_at = _running_tip(built) if status in ("LIMIT", "INTERRUPTED") else None
        failure = _failure_cause(built, snapshot) if status == "FAILURE" else None
    finally:  # also when a skill raises: stop what is running, and leave the blackboard as it was
        try:
            if built.root.status == Status.RUNNING:
                built.root.stop(Status.INVALID)  # every running node's terminate(INVALID): skills stop motions
        finally:
            built.tree.shutdown()
            built.tree.visitors.remove(snapshot)
            if view is not None:
                view.close()
    metrics = {**_world_metrics(world), **context.metrics.as_dict()}
    return RunResult(
        tree=built.document.name,
        status=status,
        ticks=ticks,
        sim_time=float(world.sim_time),
        wall_time=time.perf_counter() - start,
        metrics=metrics,
        failure=failure,
        stopped_at=stopped_at,
        limit=limit,
        parameters=dict(built.parameters),
        outputs={
            name: copy.deepcopy(py_trees.blackboard.Blackboard.get(f"/{name}"))
            for name in built.document.outputs
            if py_trees.blackboard.Blackboard.exists(f"/{name}")
        },
    )


def _tick_until_done(
    built: BuiltTree,
    world: World,
    advance: Callable[[], None],
    limits: RunLimits,
    logger: RerunLogger,
    view: RunView | None,
    start: float,
    on_tick: Callable[[py_trees.behaviour.Behaviour, int], None] | None,
) -> tuple[str, str | None, int]:
    """Tick, step, repeat: (status, limit reason, ticks)."""
    ticks = 0
    try:
        while True:
            built.tree.tick()
            ticks += 1
            if view is not None:
                view.log_tick()
            if on_tick is not None:
                on_tick(built.root, ticks)
            if built.root.status in (Status.SUCCESS, Status.FAILURE):
                return built.root.status.value, None, ticks
            advance()
            logger.set_time(ticks, world.sim_time)
            limit = _limit_reached(limits, ticks, world.sim_time, time.perf_counter() - start)
            if limit is not None:
                return "LIMIT", limit, ticks
    except KeyboardInterrupt:
        return "INTERRUPTED", None, ticks


def _built(
    tree: str | Path | TreeDocument | BuiltTree, parameters: Mapping[str, Any] | None, registry: SkillRegistry | None
) -> BuiltTree:
    if isinstance(tree, BuiltTree):
        return build_tree(tree.document, parameters) if parameters else tree
    document = tree if isinstance(tree, TreeDocument) else load_tree(tree, registry)
    return build_tree(document, parameters)


def _run_view(built: BuiltTree, logger: RerunLogger, context: SkillContext) -> RunView | None:
    if not logger.enabled:
        return None
    from .viz.run_view import RunView  # rerun is imported only when a run is viewed

    return RunView(built.root, logger, context, blackboard=built.initial_blackboard)


def _limit_reached(limits: RunLimits, ticks: int, sim_time: float, wall_time: float) -> str | None:
    if limits.max_ticks is not None and ticks >= limits.max_ticks:
        return f"max_ticks {limits.max_ticks} reached"
    if limits.max_sim_time is not None and sim_time >= limits.max_sim_time:
        return f"max_sim_time {limits.max_sim_time:g} s reached"
    if limits.max_wall_time is not None and wall_time >= limits.max_wall_time:
        return f"max_wall_time {limits.max_wall_time:g} s reached"
    return None


def _report(node: py_trees.behaviour.Behaviour) -> NodeReport:
    """The node, its feedback, and the item each enclosing ``for_each`` was on."""
    items, ancestor = [], node.parent
    while ancestor is not None:
        describe = getattr(ancestor, "describe_item", None)
        if callable(describe):
            items.append(f"{ancestor.name}: {describe()}")
        ancestor = ancestor.parent
    message = node.feedback_message + "".join(f" [{item}]" for item in reversed(items))
    return NodeReport(node_path(node), type(node).__name__, message.strip())


def _is_check(node: py_trees.behaviour.Behaviour) -> bool:
    """A node that tests and commands nothing: a blackboard condition, or a skill declared ``CONDITION``."""
    return isinstance(node, _CONDITION_TYPES) or bool(getattr(node, "CONDITION", False))


def _failure_cause(built: BuiltTree, snapshot: py_trees.visitors.SnapshotVisitor) -> NodeReport:
    """The node whose FAILURE failed the tree in the last tick, followed down from the root.

    At each failed node the walk goes on into its last failed child; in a failed fallback, into its
    last failed child that holds a failed action (a leaf that is not a check): when the primary way
    (remove the cover, then retrieve) failed and the alternative's guard (did the target come up with
    the cover?) did not hold, the reason is the primary way's, not "comparison failed". A node with no
    failed child visited (a decorator that turned a success into a failure, a timeout) is the cause.
    """
    by_id = {node.id: node for node in built.root.iterate()}
    failed = {uid for uid, status in snapshot.visited.items() if status == Status.FAILURE and uid in by_id}

    def acted(node: py_trees.behaviour.Behaviour) -> bool:
        return any(n.id in failed and not n.children and not _is_check(n) for n in node.iterate())

    node = built.root
    while True:
        children = [child for child in node.children if child.id in failed]
        if not children:
            return _report(node)
        if isinstance(node, py_trees.composites.Selector):
            children = [child for child in children if acted(child)] or children
        node = children[-1]


def _running_tip(built: BuiltTree) -> NodeReport | None:
    tip = built.tree.tip()
    return _report(tip) if tip is not None else None


def _world_metrics(world: World) -> dict[str, float]:
    metrics = getattr(world, "metrics", None)
    return dict(metrics()) if callable(metrics) else {}


def _json_plain(value: Any) -> bool:
    if isinstance(value, str | int | float | bool) or value is None:
        return True
    if isinstance(value, list):
        return all(_json_plain(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and _json_plain(v) for k, v in value.items())
    return False

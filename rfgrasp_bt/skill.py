"""Skills: py_trees behaviours with declared, typed ports.

A skill declares its ports as a class attribute (BehaviorTree.CPP's ``providedPorts``)::

    @register_skill
    class LocateRFID(Skill):
        \"\"\"Inventory the reader and estimate one tag's position.\"\"\"

        NAME = "locate_rfid"
        PORTS = {
            "tag": InputPort(str, doc="EPC of the tag to locate"),
            "estimate": OutputPort(TagEstimate, doc="where the tag is"),
        }

        def update(self) -> Status:
            estimate = self.context.rfid.locate(self.get("tag"))
            ...
            self.set("estimate", estimate)
            return Status.SUCCESS

In a tree every port is bound either to a literal or to a blackboard entry written ``"{key}"``.
Output ports must be bound to a blackboard entry. Data one skill hands another (a grasp report, the
memory of failed grasps) goes through such ports, never through hidden shared state, so the tree
validator sees every link; a port declared with ``key=`` uses that entry when the tree leaves it
unbound (Nav2's ``error_code_id`` style), and the validator still checks that something writes it.
The tree loader validates bindings against the declared types before anything runs; the skill
reads them with :meth:`Skill.get` and writes with :meth:`Skill.set` (an output it also reads back,
such as a counter, is read with :meth:`Skill.get` too).

Hardware and shared algorithms reach a skill through :class:`SkillContext`, handed to every node by
``BehaviourTree.setup(context=...)``; :meth:`Skill.update` must never block: it does a bounded
amount of work and returns RUNNING while a motion is under way.

An exception raised by a skill's ``initialise`` or ``update`` is that node's FAILURE, never a crashed
run: the exception becomes the node's feedback message, the ``skill_exceptions`` metric counts it and
the recording's feedback log shows it, so the tree can react (a ``retry``, a ``fallback``) like to any other failure.

A computation longer than a tick (a GBSP solve, a grasp decision) goes through
:meth:`SkillContext.compute`, which returns a future: in the real-time runtime it runs in a worker
thread while the node stays RUNNING and polls it; in lock-step mode it runs at once, so the node
goes on in the same tick and lock-step runs do not change. Such a computation gets its inputs as
arguments (a frame, the joint positions) and must not touch the world: the simulator and the
device clients belong to the ticking thread.
"""

from __future__ import annotations

import importlib
import inspect
import typing
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any, ClassVar

import py_trees
from py_trees.common import Access, Status

from .interfaces import Camera, CameraFrame, RFIDReader, Robot, World
from .viz.logger import NULL_LOGGER, RerunLogger

__all__ = [
    "REQUIRED",
    "Port",
    "InputPort",
    "OutputPort",
    "BlackboardRef",
    "Skill",
    "SkillContext",
    "Metrics",
    "Status",
    "OFFLOAD",
]

#: The :class:`SkillContext` resource under which a runtime offers its compute worker (an executor's ``submit``).
OFFLOAD = "offload"


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Port:
    """A declared skill port: its type, default, and what it is for."""

    type: Any
    default: Any = REQUIRED
    doc: str = ""
    direction: str = "input"  # "input" | "output"
    #: the blackboard entry (a ``{key}`` without braces) the port uses when the tree does not bind it
    key: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED and self.direction == "input" and not self.key


def InputPort(type_: Any, default: Any = REQUIRED, doc: str = "", key: str = "") -> Port:  # noqa: N802 - BT.CPP name
    """A value the skill reads: a literal in the tree, or ``{key}`` (``key``: the entry read when unbound)."""
    return Port(type_, default, doc, "input", key)


def OutputPort(type_: Any, doc: str = "", key: str = "") -> Port:  # noqa: N802 - BT.CPP name
    """A value the skill writes: always bound to ``{key}`` (``key``: the entry written when unbound)."""
    return Port(type_, REQUIRED, doc, "output", key)


@dataclass(frozen=True)
class BlackboardRef:
    """A port bound to a blackboard entry (an absolute key, namespaces already applied)."""

    key: str


class Metrics:
    """Counters and sums skills report (grasp attempts, replans, ...), summed over a run."""

    def __init__(self) -> None:
        self.values: dict[str, float] = {}

    def add(self, name: str, amount: float = 1.0) -> None:
        self.values[name] = self.values.get(name, 0.0) + amount

    def set(self, name: str, value: float) -> None:
        self.values[name] = value

    def as_dict(self) -> dict[str, float]:
        return dict(self.values)


@dataclass
class SkillContext:
    """Everything a skill may use: the interfaces, the logger, metrics, and shared algorithm state.

    ``ground truth`` is deliberately absent: skills see the world only through the interfaces.
    """

    world: World
    logger: RerunLogger = NULL_LOGGER
    metrics: Metrics = field(default_factory=Metrics)
    resources: dict[str, Any] = field(default_factory=dict)

    @property
    def robot(self) -> Robot:
        return self.world.robot

    @property
    def camera(self) -> Camera:
        return self.world.camera

    @property
    def rfid(self) -> RFIDReader:
        return self.world.rfid

    def capture(self) -> CameraFrame:
        """A wrist-camera frame with the arm itself masked out (no return on its collision spheres): what skills
        fuse and search, so that no link or finger in view is taken for something in the scene."""
        from rfgrasp_bt.motion.links import without_arm

        return without_arm(self.camera.capture(), self.robot)

    def resource(self, name: str, factory: Callable[[], Any]) -> Any:
        """A shared object (the workspace map, a loaded policy) created once per run on first use."""
        if name not in self.resources:
            self.resources[name] = factory()
        return self.resources[name]

    @property
    def realtime(self) -> bool:
        """Whether :meth:`compute` runs in a worker while the tree ticks on (the real-time runtime)."""
        return self.resources.get(OFFLOAD) is not None

    def compute(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Future[Any]:
        """``fn(*args, **kwargs)`` in the runtime's worker if it offers one (real-time), else here and now.

        The future of a computation run here is already done (its result, or the exception it raised,
        which ``result()`` raises again: the node's FAILURE).
        """
        offload = self.resources.get(OFFLOAD)
        if offload is not None:
            future: Future[Any] = offload.submit(fn, *args, **kwargs)
            return future
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # noqa: BLE001 - handed to the caller through the future, as a worker would
            future.set_exception(exc)
        return future


class Skill(py_trees.behaviour.Behaviour):
    """Base class of every registered skill."""

    NAME: ClassVar[str] = ""
    PORTS: ClassVar[dict[str, Port]] = {}
    #: Modules a skill imports lazily (torch, casadi, scipy: seconds each) that a real-time run imports
    #: at setup, before its clock starts: imported in a tick, or in the worker (which holds the
    #: interpreter meanwhile), they would stall the tree. Lock-step runs and ``validate`` stay lazy.
    PRELOAD: ClassVar[tuple[str, ...]] = ()
    #: A check: it tests the world and commands nothing (BehaviorTree.CPP's Condition). A failed
    #: fallback's report names a failed action of its children before a failed check.
    CONDITION: ClassVar[bool] = False

    def __init__(self, name: str, bindings: dict[str, Any] | None = None) -> None:
        super().__init__(name=name)
        self._bindings: dict[str, Any] = {}
        self.context: SkillContext | None = None
        self._blackboard = self.attach_blackboard_client(name=f"{name}")
        bindings = dict(bindings or {})
        unknown = set(bindings) - set(self.PORTS)
        if unknown:
            raise ValueError(f"{self.NAME}: unknown port(s) {sorted(unknown)}; ports are {sorted(self.PORTS)}")
        for port_name, port in self.PORTS.items():
            if port_name in bindings:
                value = bindings[port_name]
            elif port.key:
                value = BlackboardRef(f"/{port.key}")
            elif port.default is not REQUIRED:
                value = port.default
            else:
                raise ValueError(f"{self.NAME}: missing required port '{port_name}'")
            if isinstance(value, BlackboardRef):
                access = Access.WRITE if port.direction == "output" else Access.READ
                self._blackboard.register_key(key=value.key, access=access)
            elif port.direction == "output":
                raise ValueError(f"{self.NAME}: output port '{port_name}' must be bound to a {{key}}")
            self._bindings[port_name] = value

    # Lifecycle ----------------------------------------------------------------------------------

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        """py_trees' tick, with an exception in ``initialise``/``update`` turned into FAILURE."""
        try:
            yield from super().tick()
        except Exception as exc:  # noqa: BLE001 - a skill's error is its node's FAILURE, with the reason
            self._fail_with(exc)
            yield self

    def _fail_with(self, exc: Exception) -> None:
        reason = f"raised {type(exc).__name__}: {exc}"
        try:
            self.stop(Status.FAILURE)  # terminate(): the skill stops whatever it started
        except Exception as stop_exc:  # noqa: BLE001 - the first error is the one to report
            reason += f" (and stopping it raised {type(stop_exc).__name__}: {stop_exc})"
        self.status = Status.FAILURE
        self.feedback_message = reason
        if self.context is not None:
            self.context.metrics.add("skill_exceptions")

    def halted(self, new_status: Status) -> bool:
        """Whether ``terminate(new_status)`` comes from the tree halting this skill while it runs: the one time a
        skill stops the motion it started. py_trees calls ``terminate`` before it sets ``status``, so ``status``
        is still what the last tick returned. A skill that ended is reset to INVALID later, when whatever the arm
        does belongs to another skill (stress soft_cover 1013: a drag that had ended stopped the arm on its reset,
        which let go of the squeeze on the target another skill had lifted, and the target fell)."""
        return new_status == Status.INVALID and self.status == Status.RUNNING

    def setup(self, **kwargs: Any) -> None:
        context = kwargs.get("context")
        if context is not None:
            self.context = context
            if OFFLOAD in context.resources:
                for module in self.PRELOAD:
                    importlib.import_module(module)

    @property
    def ctx(self) -> SkillContext:
        """The context, which must have been given through ``setup(context=...)``."""
        if self.context is None:
            raise RuntimeError(f"skill '{self.name}' was ticked before setup(context=...)")
        return self.context

    # Ports --------------------------------------------------------------------------------------

    def get(self, port: str) -> Any:
        """The value bound to an input port (a literal, or the blackboard entry's current value)."""
        value = self._bindings[port]
        if isinstance(value, BlackboardRef):
            return self._blackboard.get(value.key)
        return value

    def has(self, port: str) -> bool:
        """Whether the port's blackboard entry exists yet (always True for literals)."""
        value = self._bindings[port]
        if isinstance(value, BlackboardRef):
            return bool(self._blackboard.exists(value.key))
        return True

    def set(self, port: str, value: Any) -> None:
        """Write an output port's blackboard entry."""
        ref = self._bindings[port]
        if not isinstance(ref, BlackboardRef):
            raise RuntimeError(f"{self.NAME}: port '{port}' is not bound to a blackboard entry")
        self._blackboard.set(ref.key, value, overwrite=True)

    def binding(self, port: str) -> Any:
        return self._bindings[port]

    @classmethod
    def describe(cls) -> dict[str, Any]:
        """Machine-readable description: used by ``rfgrasp skills --json`` and the JSON Schema."""
        return {
            "name": cls.NAME,
            "doc": inspect.cleandoc(cls.__doc__ or ""),
            "condition": cls.CONDITION,
            "ports": {
                name: {
                    "type": _type_name(port.type),
                    "direction": port.direction,
                    "required": port.required,
                    "default": f"{{{port.key}}}" if port.key else None if port.default is REQUIRED else port.default,
                    "doc": port.doc,
                }
                for name, port in cls.PORTS.items()
            },
        }


def _type_name(t: Any) -> str:
    if t is typing.Any:
        return "any"
    return getattr(t, "__name__", str(t))

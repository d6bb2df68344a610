"""The py_trees behaviours the tree language adapts (subclasses, same semantics otherwise), and its leaves.

- py_trees' :class:`~py_trees.decorators.Timeout` measures wall-clock time (``time.monotonic``). A
  tree here is ticked as fast as the simulation runs, so "give up after 30 s" must mean 30 s of the
  *world's* time: :class:`SimTimeout` reads the clock of the world handed to
  ``setup(context=SkillContext(world, ...))``.
- py_trees' :class:`~py_trees.decorators.ForEach` ticks its child once even when the list is empty
  (the child then reads an item that was never written): :class:`ForEach` succeeds at once instead.
- :class:`SimSleep` (BT.CPP ``Sleep``) waits on the same simulated clock as :class:`SimTimeout`.
- :class:`CompareEntries` is py_trees' ``CheckBlackboardVariableValue`` with a second entry in place of
  the literal; :class:`CopyEntry` is ``SetBlackboardVariable`` from another entry, FAILURE (not an
  exception) while that entry is unwritten.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator, Sized
from typing import Any

import py_trees
from py_trees.common import Status

__all__ = ["SimTimeout", "SimSleep", "ForEach", "CompareEntries", "CopyEntry"]


class _SimClock:
    """The world's ``sim_time``, handed over by ``setup(context=SkillContext(world, ...))``."""

    name: str
    _clock: Callable[[], float] | None = None

    def setup(self, **kwargs: Any) -> None:
        context = kwargs.get("context")
        if context is not None:
            self._clock = lambda: float(context.world.sim_time)

    def _now(self) -> float:
        if self._clock is None:
            raise RuntimeError(f"'{self.name}' was ticked before setup(context=...) gave it a world clock")
        return self._clock()


class SimTimeout(_SimClock, py_trees.decorators.Timeout):
    """:class:`py_trees.decorators.Timeout` on the world's simulated clock."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, duration: float) -> None:
        super().__init__(name=name, child=child, duration=duration)

    def initialise(self) -> None:
        self.finish_time = self._now() + self.duration
        self.feedback_message = ""

    def update(self) -> Status:
        now = self._now()
        if self.decorated.status == Status.RUNNING and now >= self.finish_time:
            self.feedback_message = f"timed out after {self.duration:g} s of simulated time"
            self.decorated.stop(Status.INVALID)
            return Status.FAILURE
        if self.decorated.status == Status.RUNNING:
            self.feedback_message = f"{self.finish_time - now:.2f} s of simulated time left"
        else:
            self.feedback_message = "child finished before the timeout"
        return self.decorated.status


class ForEach(py_trees.decorators.ForEach):
    """:class:`py_trees.decorators.ForEach` that does not tick its child for an empty list.

    It also counts its items, so a failure report can say which item the child failed on.
    """

    def initialise(self) -> None:
        self.item_index, self.item = 0, None
        super().initialise()

    def _advance(self) -> None:
        super()._advance()
        self.item_index, self.item = self.item_index + 1, self._current_item

    def describe_item(self) -> str:
        """``item 2 ('E200-0002')``: the item the child is (or was last) on, 1-based."""
        return f"item {self.item_index} ({self.item!r})"

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            items = self.blackboard.get(self.source_key)
            if isinstance(items, Sized) and len(items) == 0:
                self.feedback_message = "no items"
                self.stop(Status.SUCCESS)
                yield self
                return
        yield from super().tick()


class SimSleep(_SimClock, py_trees.behaviour.Behaviour):
    """RUNNING for ``seconds`` of simulated time, then SUCCESS (BT.CPP ``Sleep``)."""

    def __init__(self, name: str, seconds: float) -> None:
        super().__init__(name=name)
        self.seconds = seconds
        self.finish_time = 0.0

    def initialise(self) -> None:
        self.finish_time = self._now() + self.seconds

    def update(self) -> Status:
        left = self.finish_time - self._now()
        if left > 1e-9:
            self.feedback_message = f"{left:.2f} s of simulated time left"
            return Status.RUNNING
        self.feedback_message = f"slept {self.seconds:g} s"
        return Status.SUCCESS


class CompareEntries(py_trees.behaviour.Behaviour):
    """SUCCESS when ``compare(entry, other entry)`` holds; FAILURE otherwise or while either is unwritten."""

    def __init__(self, name: str, key: str, other: str, compare: Callable[[Any, Any], bool], symbol: str) -> None:
        super().__init__(name=name)
        self.key, self.other, self.compare, self.symbol = key, other, compare, symbol
        self.blackboard = self.attach_blackboard_client()
        for entry in {key, other}:
            self.blackboard.register_key(key=entry, access=py_trees.common.Access.READ)

    def update(self) -> Status:
        missing = [entry for entry in (self.key, self.other) if not self.blackboard.exists(entry)]
        if missing:
            self.feedback_message = f"'{missing[0]}' has not been written"
            return Status.FAILURE
        left, right = self.blackboard.get(self.key), self.blackboard.get(self.other)
        try:
            holds = bool(self.compare(left, right))
        except TypeError as exc:
            self.feedback_message = f"cannot compare {left!r} {self.symbol} {right!r}: {exc}"
            return Status.FAILURE
        self.feedback_message = f"{left!r} {self.symbol} {right!r}: {'holds' if holds else 'does not hold'}"
        return Status.SUCCESS if holds else Status.FAILURE


class CopyEntry(py_trees.behaviours.SetBlackboardVariable):
    """:class:`py_trees.behaviours.SetBlackboardVariable` whose value is another entry's (copied)."""

    def __init__(self, name: str, variable_name: str, source: str) -> None:
        super().__init__(name=name, variable_name=variable_name, variable_value=self._value, overwrite=True)
        self.source = source
        self.blackboard.register_key(key=source, access=py_trees.common.Access.READ)

    def _value(self) -> Any:
        return copy.deepcopy(self.blackboard.get(self.source))

    def update(self) -> Status:
        if not self.blackboard.exists(self.source):
            self.feedback_message = f"'{self.source}' has not been written"
            return Status.FAILURE
        return super().update()

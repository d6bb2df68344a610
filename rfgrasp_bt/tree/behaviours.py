"""The two py_trees decorators the tree language adapts (subclasses, same semantics otherwise).

- py_trees' :class:`~py_trees.decorators.Timeout` measures wall-clock time (``time.monotonic``). A
  tree here is ticked as fast as the simulation runs, so "give up after 30 s" must mean 30 s of the
  *world's* time: :class:`SimTimeout` reads the clock of the world handed to
  ``setup(context=SkillContext(world, ...))``.
- py_trees' :class:`~py_trees.decorators.ForEach` ticks its child once even when the list is empty
  (the child then reads an item that was never written): :class:`ForEach` succeeds at once instead.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sized
from typing import Any

import py_trees
from py_trees.common import Status

__all__ = ["SimTimeout", "ForEach"]


class SimTimeout(py_trees.decorators.Timeout):
    """:class:`py_trees.decorators.Timeout` on the world's simulated clock."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, duration: float) -> None:
        super().__init__(name=name, child=child, duration=duration)
        self._clock: Callable[[], float] | None = None

    def setup(self, **kwargs: Any) -> None:
        context = kwargs.get("context")
        if context is not None:
            self._clock = lambda: float(context.world.sim_time)

    def _now(self) -> float:
        if self._clock is None:
            raise RuntimeError(f"timeout '{self.name}' was ticked before setup(context=...) gave it a world clock")
        return self._clock()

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

"""The BehaviorTree.CPP v4 control nodes py_trees does not ship: IfThenElse, WhileDoElse, Switch and a
Parallel with success / failure thresholds.

Each is a :class:`py_trees.composites.Composite` with the BT.CPP semantics (``IfThenElse`` keeps
its branch while it runs; ``WhileDoElse`` and ``Switch`` re-check every tick and halt the branch
they leave). When one finishes, its running children are stopped, as py_trees' ``Parallel`` does.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import py_trees
from py_trees.common import Access, Status

__all__ = ["IfThenElse", "Switch", "ThresholdParallel"]


class _Control(py_trees.composites.Composite):
    def stop(self, new_status: Status = Status.INVALID) -> None:
        for child in self.children:
            if child.status == Status.RUNNING:
                child.stop(Status.INVALID)
        super().stop(new_status)

    def _reset(self) -> None:
        for child in self.children:
            if child.status != Status.INVALID:
                child.stop(Status.INVALID)
        self.current_child = None
        self.initialise()

    def _run(self, child: py_trees.behaviour.Behaviour) -> Iterator[py_trees.behaviour.Behaviour]:
        """Tick ``child`` (halting a different running one) and take its status."""
        for other in self.children:
            if other is not child and other.status == Status.RUNNING:
                other.stop(Status.INVALID)
        self.current_child = child
        yield from child.tick()
        if child.status == Status.RUNNING:
            self.status = Status.RUNNING
        else:
            self.stop(child.status)
        yield self


class IfThenElse(_Control):
    """Children: condition, then, optional else. ``reactive`` (WhileDoElse) re-checks the condition every tick.

    Without an else branch, a failed condition is FAILURE. A RUNNING condition is RUNNING.
    """

    def __init__(self, name: str, children: Sequence[py_trees.behaviour.Behaviour], reactive: bool) -> None:
        super().__init__(name=name, children=list(children))
        self.reactive = reactive

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self._reset()
        condition = self.children[0]
        if self.reactive or self.current_child in (None, condition):
            yield from condition.tick()
            if condition.status == Status.RUNNING:
                self.current_child, self.status = condition, Status.RUNNING
                yield self
                return
            branch = 1 if condition.status == Status.SUCCESS else 2
            if branch >= len(self.children):
                self.stop(Status.FAILURE)
                yield self
                return
            yield from self._run(self.children[branch])
            return
        yield from self._run(self.current_child)


class Switch(_Control):
    """Tick the child whose case equals the entry's value, the last child when none does (BT.CPP SwitchN).

    The entry is read every tick; a change of case halts the running child. Values are compared as
    written and as text (BT.CPP compares strings), so ``2`` matches case ``"2"``.
    """

    def __init__(self, name: str, key: str, cases: Sequence[Any], children: Sequence[py_trees.behaviour.Behaviour]):
        super().__init__(name=name, children=list(children))
        self.key = key
        self.cases = list(cases)
        self.blackboard = self.attach_blackboard_client()
        self.blackboard.register_key(key=key, access=Access.READ)

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self._reset()
        index = len(self.cases)
        if self.blackboard.exists(self.key):
            value = self.blackboard.get(self.key)
            for i, case in enumerate(self.cases):
                if value == case or str(value) == str(case):
                    index = i
                    break
        self.feedback_message = f"case {self.cases[index]!r}" if index < len(self.cases) else "default"
        yield from self._run(self.children[index])


class ThresholdParallel(_Control):
    """Tick every unfinished child each tick (BT.CPP Parallel): SUCCESS once ``success_threshold`` children
    have succeeded, FAILURE once ``failure_threshold`` have failed or success can no longer be reached.

    ``-1`` means all children. Children that finished are not ticked again until the parallel restarts.
    """

    def __init__(
        self,
        name: str,
        children: Sequence[py_trees.behaviour.Behaviour],
        success_threshold: int = -1,
        failure_threshold: int = 1,
    ) -> None:
        super().__init__(name=name, children=list(children))
        count = len(self.children)
        self.success_threshold = count if success_threshold == -1 else success_threshold
        self.failure_threshold = count if failure_threshold == -1 else failure_threshold

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self._reset()
        for child in self.children:
            if child.status not in (Status.SUCCESS, Status.FAILURE):
                yield from child.tick()
        successes = sum(child.status == Status.SUCCESS for child in self.children)
        failures = sum(child.status == Status.FAILURE for child in self.children)
        self.feedback_message = f"{successes} succeeded, {failures} failed of {len(self.children)}"
        self.current_child = self.children[-1]
        if successes >= self.success_threshold:
            self.stop(Status.SUCCESS)
        elif failures >= self.failure_threshold or len(self.children) - failures < self.success_threshold:
            self.stop(Status.FAILURE)
        else:
            self.status = Status.RUNNING
        yield self

"""Small fake skills for framework tests: deterministic, instantaneous, no simulator.

They run in :class:`fakes.ClockWorld` and are registered in their own :class:`SkillRegistry`
(:func:`fake_registry`), never in the project registry.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from rfgrasp_bt.interfaces import TagEstimate
from rfgrasp_bt.registry import SkillRegistry
from rfgrasp_bt.skill import InputPort, OutputPort, Skill, Status


class SucceedAfter(Skill):
    """RUNNING for ``ticks - 1`` ticks, then SUCCESS."""

    NAME = "succeed_after"
    PORTS = {"ticks": InputPort(int, 1, "ticks until success")}

    def initialise(self) -> None:
        self.count = 0

    def update(self) -> Status:
        self.count += 1
        self.ctx.metrics.add("fake_ticks")
        if self.count >= self.get("ticks"):
            return Status.SUCCESS
        self.feedback_message = f"tick {self.count} of {self.get('ticks')}"
        return Status.RUNNING


class FailWith(Skill):
    """Fail at once with a feedback message."""

    NAME = "fail_with"
    PORTS = {"message": InputPort(str, "failed", "the feedback message")}

    def update(self) -> Status:
        self.feedback_message = self.get("message")
        return Status.FAILURE


class Flaky(Skill):
    """Fail the first ``failures`` times it runs (over the whole run), then succeed."""

    NAME = "flaky"
    PORTS = {"failures": InputPort(int, doc="runs that fail first")}

    def setup(self, **kwargs: Any) -> None:
        super().setup(**kwargs)
        self.runs = 0

    def update(self) -> Status:
        self.runs += 1
        self.ctx.metrics.add("flaky_runs")
        if self.runs <= self.get("failures"):
            self.feedback_message = f"run {self.runs} failed"
            return Status.FAILURE
        return Status.SUCCESS


class LocateTag(Skill):
    """Write an estimate (a string) for a tag."""

    NAME = "locate_tag"
    PORTS = {
        "tag": InputPort(str, doc="EPC"),
        "estimate": OutputPort(str, doc="where the tag is"),
    }

    def update(self) -> Status:
        self.set("estimate", f"estimate-of-{self.get('tag')}")
        return Status.SUCCESS


class Record(Skill):
    """Append what it reads to the world's notebook."""

    NAME = "record"
    PORTS = {
        "value": InputPort(Any, doc="what to record"),
        "label": InputPort(str, "value", "a label"),
    }

    def update(self) -> Status:
        self.ctx.world.records.append((self.get("label"), self.get("value")))
        return Status.SUCCESS


class ListTargets(Skill):
    """Write a list of ``count`` target names."""

    NAME = "list_targets"
    PORTS = {
        "count": InputPort(int, 3, "how many"),
        "targets": OutputPort(list[str], doc="the names"),
    }

    def update(self) -> Status:
        self.set("targets", [f"t{i}" for i in range(self.get("count"))])
        return Status.SUCCESS


class WaitSim(Skill):
    """RUNNING until ``seconds`` of simulated time have passed since it started."""

    NAME = "wait_sim"
    PORTS = {"seconds": InputPort(float, doc="simulated seconds")}

    def initialise(self) -> None:
        self.start = self.ctx.world.sim_time

    def update(self) -> Status:
        if self.ctx.world.sim_time - self.start >= self.get("seconds"):
            return Status.SUCCESS
        self.feedback_message = "waiting"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.halted(new_status):
            self.ctx.world.records.append(("stopped", self.name))


class Typed(Skill):
    """Ports of many types, for the literal type checks."""

    NAME = "typed"
    PORTS = {
        "speed": InputPort(float, 1.0, "m/s"),
        "count": InputPort(int, 1),
        "flag": InputPort(bool, False),
        "point": InputPort(np.ndarray, None, "xyz"),
        "mode": InputPort(Literal["fast", "slow"], "fast"),
        "names": InputPort(list[str], []),
        "estimate": InputPort(TagEstimate | None, None, "a tag estimate"),
        "text": InputPort(str, "", "any text"),
    }

    def update(self) -> Status:
        self.ctx.world.records.append(("typed", {port: self.get(port) for port in self.PORTS}))
        return Status.SUCCESS


FAKE_SKILLS: list[type[Skill]] = [SucceedAfter, FailWith, Flaky, LocateTag, Record, ListTargets, WaitSim, Typed]


def fake_registry() -> SkillRegistry:
    registry = SkillRegistry()
    for cls in FAKE_SKILLS:
        registry.register(cls)
    return registry

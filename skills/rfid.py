"""RFID skills: read the reader, fuse several reads into one estimate, select tags, check where tags are.

The reader answers one inventory / localisation round per call. A skill does at most one round per
tick (bounded work) and fuses the rounds it has collected, because a single read carries
centimetre-scale noise and may be missed; several fused reads are what the servo and the grasp use.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rfgrasp_bt.interfaces import TagEstimate, TagInfo
from rfgrasp_bt.perception.rf_reads import TagReadings, attributes_match, tag_follows_tool
from rfgrasp_bt.registry import register_skill
from rfgrasp_bt.skill import InputPort, OutputPort, Skill, Status

#: The port of the skills that check an RF fix against a place (``tags_in_place``, ``place_in_bin``).
ON_TABLE = InputPort(bool, True, doc="the place stands on the table: a fix under its floor, within its walls, is in")

__all__ = [
    "LocateRFID",
    "SelectTargets",
    "TagsInPlace",
    "TagInPlace",
    "TagInGripper",
]


@register_skill
class LocateRFID(Skill):
    """Localise one RFID tag: inventory the reader, then fuse several localisation reads into one estimate.

    One reader round per tick. SUCCESS with the fused estimate (inverse-covariance weighted) once
    ``reads`` reads are in, or at least one after ``max_rounds`` rounds. FAILURE when the tag never
    answers the inventory or is never localised, naming the tags that did answer.
    """

    NAME = "locate_rfid"
    PORTS = {
        "tag": InputPort(str, doc="EPC of the tag to locate"),
        "estimate": OutputPort(TagEstimate, doc="fused position estimate with its covariance (world frame)"),
        "reads": InputPort(int, 5, doc="localisation reads to fuse"),
        "max_rounds": InputPort(int, 20, doc="reader rounds to try before giving up"),
    }

    def initialise(self) -> None:
        self._readings = TagReadings(str(self.get("tag")), int(self.get("reads")), int(self.get("max_rounds")))
        self._seen: set[str] = set()

    def update(self) -> Status:
        readings = self._readings
        if readings.rounds == 0 or readings.epc not in self._seen:
            self._seen.update(info.epc for info in self.ctx.rfid.inventory())
        readings.read(self.ctx.rfid)
        if not readings.complete:
            self.feedback_message = f"{len(readings.estimates)}/{readings.reads} reads of '{readings.epc}'"
            return Status.RUNNING
        fused = readings.fused()
        if fused is None:
            answered = ", ".join(sorted(self._seen)) or "no tag"
            if readings.epc in self._seen:
                self.feedback_message = f"{readings.describe_miss()} (it answers the inventory but cannot be localised)"
            else:
                self.feedback_message = f"{readings.describe_miss()}; the inventory saw: {answered}"
            return Status.FAILURE
        self.set("estimate", fused)
        if self.ctx.logger.enabled:
            import rerun as rr

            self.ctx.logger.log(
                f"rfid/located/{readings.epc}",
                rr.Ellipsoids3D(centers=[fused.position], half_sizes=[2.0 * fused.std], colors=[(230, 60, 60)]),
            )
        p, s = fused.position, fused.std
        self.feedback_message = (
            f"'{readings.epc}' at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, std {1000 * float(s.max()):.0f} mm "
            f"from {len(readings.estimates)} reads"
        )
        return Status.SUCCESS


@register_skill
class SelectTargets(Skill):
    """Select every tag whose attributes match a query (e.g. ``{category: bottle}`` or ``{size: [.05, .05, .1]}``).

    Unions inventory rounds (one per tick, since a round can miss tags) until ``quiet_rounds`` rounds in a row
    have found no tag the earlier ones had not (``max_rounds`` at most), then writes the matching EPCs,
    sorted, to a blackboard list. A fixed count of rounds under-counts when the reader misses often (stress
    suite, prioritized_sorting seed 303: three rounds at a 19 % miss rate never saw one of four items, which
    stayed on the table), and so do three quiet rounds (1106: at a 28 % miss rate one of five tags was missed four
    rounds in a row, and the tree ended SUCCESS with that item on the table); eight make such a run of misses a
    1-in-100,000 event at that rate, for 0.25 s more of reading. Numbers and dimension lists match within
    ``tolerance``. FAILURE when fewer than ``min_count`` tags match, listing what the inventory saw.
    """

    NAME = "select_targets"
    PORTS = {
        "query": InputPort(dict[str, Any], doc="attribute name -> wanted value; every entry must match"),
        "targets": OutputPort(list[str], doc="EPCs of the matching tags, sorted"),
        "quiet_rounds": InputPort(int, 8, doc="rounds in a row that find no new tag before the list counts as whole"),
        "max_rounds": InputPort(int, 30, doc="inventory rounds at most"),
        "tolerance": InputPort(float, 0.005, doc="allowed difference for numeric attributes (m for dimensions)"),
        "min_count": InputPort(int, 1, doc="fewest matches that count as success"),
    }

    def initialise(self) -> None:
        self._tags: dict[str, TagInfo] = {}
        self._rounds = 0
        self._quiet = 0

    def update(self) -> Status:
        new = [info for info in self.ctx.rfid.inventory() if info.epc not in self._tags]
        self._tags.update((info.epc, info) for info in new)
        self._rounds += 1
        self._quiet = 0 if new else self._quiet + 1
        if self._quiet < int(self.get("quiet_rounds")) and self._rounds < int(self.get("max_rounds")):
            self.feedback_message = f"inventory round {self._rounds}: {len(self._tags)} tags"
            return Status.RUNNING
        query = dict(self.get("query"))
        tolerance = float(self.get("tolerance"))
        matches = sorted(epc for epc, info in self._tags.items() if attributes_match(info.attributes, query, tolerance))
        if len(matches) < int(self.get("min_count")):
            seen = "; ".join(f"{epc} {dict(info.attributes)}" for epc, info in sorted(self._tags.items())) or "no tag"
            self.feedback_message = f"{len(matches)} tag(s) match {query} (need {self.get('min_count')}); saw: {seen}"
            return Status.FAILURE
        self.set("targets", matches)
        self.feedback_message = f"{len(matches)} of {len(self._tags)} tags match {query}: {', '.join(matches)}"
        return Status.SUCCESS


@register_skill
class TagsInPlace(Skill):
    """Condition: every listed tag's fused RF estimate lies inside a named place (a bin).

    This is how a sorting task declares completion: from the RF reader, not from what the robot
    believes it did. FAILURE names the tags outside (or unread) and where they read.
    """

    NAME = "tags_in_place"
    CONDITION = True
    PORTS = {
        "tags": InputPort(list[str], doc="EPCs that must all be inside the place"),
        "place": InputPort(str, doc="name of a place from world.places(), e.g. 'bin'"),
        "reads": InputPort(
            int, 8, doc="reads fused per tag: enough for the outlier gate to drop a multipath read (3 were not)"
        ),
        "margin": InputPort(float, 0.02, doc="tolerance around the place's box (m), for RF noise"),
        "on_table": ON_TABLE,
    }

    def _tags(self) -> list[str]:
        return [str(t) for t in self.get("tags")]

    def initialise(self) -> None:
        tags = self._tags()
        self._pending = [TagReadings(epc, int(self.get("reads")), 3 * int(self.get("reads"))) for epc in tags]
        self._done: list[TagReadings] = []

    def update(self) -> Status:
        places = self.ctx.world.places()
        name = str(self.get("place"))
        if name not in places:
            self.feedback_message = f"no place '{name}'; the work cell has: {', '.join(sorted(places)) or 'none'}"
            return Status.FAILURE
        if self._pending:
            readings = self._pending[0]
            readings.read(self.ctx.rfid)
            if readings.complete:
                self._done.append(self._pending.pop(0))
            if self._pending:
                self.feedback_message = f"reading tags: {len(self._done)}/{len(self._done) + len(self._pending)}"
                return Status.RUNNING
        place, margin = places[name], float(self.get("margin"))
        outside = []
        for readings in self._done:
            fused = readings.fused()
            if fused is None:
                outside.append(f"{readings.epc} (not read)")
            elif not place.contains(fused.position, margin, below_floor=bool(self.get("on_table"))):
                p = fused.position
                outside.append(f"{readings.epc} at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f})")
        if outside:
            self.feedback_message = f"not in '{name}': {', '.join(outside)}"
            return Status.FAILURE
        self.feedback_message = f"all {len(self._done)} tag(s) read inside '{name}'"
        return Status.SUCCESS


@register_skill
class TagInPlace(TagsInPlace):
    """Condition: one tag's fused RF estimate lies inside a named place: an item a sorting tree need not
    retrieve again (stress sorting seed 460: released on the others in the bin, it read above the rim, fell in,
    and nine grasps into the bin followed)."""

    NAME = "tag_in_place"
    PORTS = {
        "tag": InputPort(str, doc="EPC of the tag that must be inside the place"),
        **{name: port for name, port in TagsInPlace.PORTS.items() if name != "tags"},
    }

    def _tags(self) -> list[str]:
        return [str(self.get("tag"))]


@register_skill
class TagInGripper(Skill):
    """Condition: the tag's fused RF estimate is at the gripper and off the table, i.e. the item is held.

    Without ``before`` stateless, so it can follow any skill that lifted something; with it (the
    estimate from before the lift) the tag must also have risen, which a biased estimate cannot fake.
    """

    NAME = "tag_in_gripper"
    CONDITION = True
    PORTS = {
        "tag": InputPort(str, doc="EPC of the tag"),
        "reads": InputPort(int, 3, doc="reads fused"),
        "reach": InputPort(float, 0.12, doc="largest tag-to-tool distance of a held item (m)"),
        "min_lift": InputPort(float, 0.08, doc="lowest tag height above the table of a held item (m)"),
        "before": InputPort(
            TagEstimate | None, None, doc="the tag's estimate before the lift, e.g. {target_estimate}: it must rise"
        ),
        "min_rise": InputPort(float, 0.05, doc="how far the tag must have risen since 'before' (m)"),
    }

    def initialise(self) -> None:
        reads = int(self.get("reads"))
        self._readings = TagReadings(str(self.get("tag")), reads, 3 * reads)

    def update(self) -> Status:
        self._readings.read(self.ctx.rfid)
        if not self._readings.complete:
            return Status.RUNNING
        fused = self._readings.fused()
        if fused is None:
            self.feedback_message = self._readings.describe_miss()
            return Status.FAILURE
        tool = self.ctx.robot.tool_pose()[:3, 3]
        before: TagEstimate | None = self.get("before")
        held = tag_follows_tool(
            fused, tool, float(self.get("reach")), float(self.get("min_lift")), before, float(self.get("min_rise"))
        )
        distance = float(np.linalg.norm(fused.position - tool))
        state = "in the gripper" if held else "not in the gripper"
        self.feedback_message = f"'{fused.epc}' {state}: {100 * distance:.0f} cm from the tool"
        if before is not None:
            self.feedback_message += f", risen {100 * float(fused.position[2] - before.position[2]):.0f} cm"
        return Status.SUCCESS if held else Status.FAILURE

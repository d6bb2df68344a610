"""Pick-and-place skills that task trees compose: go home, set an item aside, place it in a bin, remove a cover.

Every motion is a script of steps from the motion layer (:mod:`rfgrasp_bt.motion`), advanced once per
tick. How many items were set aside or placed so far (so successive items spread out) is an
in-and-out port, read back and written one higher, so a tree shares it explicitly between skills.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Future
from typing import TYPE_CHECKING

import numpy as np

from rfgrasp_bt.grasping.clearance import arm_reaches, arm_transit_height, camera_clearance, transit_height
from rfgrasp_bt.grasping.cover_drag import DRAG_LENGTH, CoverDrag, find_cover_drag
from rfgrasp_bt.grasping.report import GraspReport
from rfgrasp_bt.grasping.top_surface import TopSurfaceGrasp, find_top_surface_grasp, local_heightmaps
from rfgrasp_bt.interfaces import CameraFrame, TagEstimate
from rfgrasp_bt.motion import (
    CARRY_HEIGHT,
    GRIPPER_OPEN,
    STILL_HOLDING,
    GraspPrimitive,
    GripperMove,
    MotionScript,
    Pause,
    Step,
    ToolMove,
    carry_steps,
    choose_set_aside_spot,
    lift_steps,
    look_down_steps,
    lowering_steps,
    release_height_clear_of,
    release_steps,
    settle_ticks,
    spread_spot,
    tool_yaw,
    top_down_pose,
)
from rfgrasp_bt.motion.grasp import APPROACH_HEIGHT
from rfgrasp_bt.perception.rf_reads import TagReadings, tag_follows_tool
from rfgrasp_bt.registry import register_skill
from rfgrasp_bt.skill import InputPort, OutputPort, Port, Skill, Status
from rfgrasp_bt.skills.grasping import GRASP_FAILURES_METRIC, remember_tried
from rfgrasp_bt.skills.rfid import ON_TABLE

if TYPE_CHECKING:
    from rfgrasp_bt.perception.heightmap import HeightMaps
    from rfgrasp_bt.perception.workspace_map import WorkspaceMap

__all__ = ["LOOK_BACK_HEIGHT", "MoveHome", "SetAside", "PlaceInBin", "RemoveCover", "DragCover"]


def _set_aside_count_port() -> Port:
    """The counter ``set_aside`` and ``remove_cover`` share: one entry, so their items spread out together."""
    return OutputPort(
        int,
        doc="items set aside so far (read back, written one higher): successive items spread out",
        key="items_set_aside",
    )


def _count(skill: Skill, port: str) -> int:
    """An in-and-out counter port's value so far (0 before anything wrote it)."""
    return int(skill.get(port)) if skill.has(port) else 0


#: Tool height (m) of the look back over the target's region once what lay there is set aside.
LOOK_BACK_HEIGHT = 0.42


def _look_back(skill: Skill, xy: np.ndarray) -> MotionScript:
    """To above ``xy`` (the target's region), looking down: what was taken from there still stands in the map
    until a frame sees the place again, and the frames taken at the set-aside place do not look there (stress
    soft_cover seed 325: a removed cover kept the map 5-9 cm high around the target, and two grasps closed over
    its top). Advanced by :func:`_advance_look_back`."""
    return MotionScript(skill.ctx.robot, look_down_steps(skill.ctx.robot, xy, LOOK_BACK_HEIGHT))


def _advance_look_back(skill: Skill, script: MotionScript, done: str) -> Status:
    """RUNNING while the look back moves; then its frame fused into the map the servo and the grasp read, and
    SUCCESS: the item is off either way (``done`` says how), a look back out of reach is only skipped."""
    status = script.advance()
    if status == Status.RUNNING:
        skill.feedback_message = f"{done}; looking back at the target: {script.current}"
        return status
    if status == Status.SUCCESS:
        from rfgrasp_bt.perception.workspace_map import WorkspaceMap

        skill.ctx.resource("workspace_map", WorkspaceMap).integrate(skill.ctx.capture())
    skill.feedback_message = done + ("" if status == Status.SUCCESS else f" ({script.error})")
    return Status.SUCCESS


def _hangs_from_the_jaws(skill: Skill) -> bool:
    """Whether the wrist camera sees something hanging below jaws that read empty (a thin fold or edge held)."""
    from rfgrasp_bt.perception.hanging import something_hangs
    from rfgrasp_bt.perception.workspace_map import WorkspaceMap

    frame = skill.ctx.capture()  # not fused: what hangs from the jaws is no obstacle where it hangs
    cautious = skill.ctx.resource("workspace_map", WorkspaceMap).cautious_heightmaps()
    return something_hangs(frame, skill.ctx.robot.tool_pose()[:3, 3], cautious)


def _carry_on_if_hanging(skill: Skill, script: MotionScript) -> MotionScript | None:
    """The rest of a carry whose slip check fired, with no slip check, where the wrist camera sees the item still
    hang from the jaws; None where it does not. A thin fold or edge held in the jaws can close them below
    :data:`STILL_HOLDING` on the way (stress soft_cover 1153: a cover's fold from 4 to 2.9 mm): the skill failed with
    the item in the jaws, which kept it hanging under the camera through every later grasp. An item held by its
    edge as the lift starts still rests on the pile, hangs from nothing and fails as before (multi_pile 1157: it fell
    beside the target where the next grasp opened the jaws). One that has just fallen below the jaws at the set-aside
    place can read as hanging: the carry then only goes on to the release there."""
    if script.slipped_during is None or not _hangs_from_the_jaws(skill):
        return None
    skill.ctx.metrics.add("carries_held_thin")
    return MotionScript(skill.ctx.robot, script.steps[script.index :])


@register_skill
class MoveHome(Skill):
    """Move the tool to a home pose above the table (top-down), from where the camera overlooks the workspace."""

    NAME = "move_home"
    PORTS = {
        "position": InputPort(list[float], [0.05, 0.0, 0.45], doc="tool position [x, y, z] in the world frame (m)"),
        "yaw": InputPort(float, 0.0, doc="jaw yaw about the vertical (rad)"),
    }

    def initialise(self) -> None:
        x, y, z = (float(v) for v in self.get("position"))
        steps: list[Step] = [ToolMove((x, y, z), float(self.get("yaw")), label="home")]
        if self.ctx.robot.tool_pose()[2, 3] < CARRY_HEIGHT - 0.02:
            steps = lift_steps(self.ctx.robot) + steps
        self._script = MotionScript(self.ctx.robot, steps)

    def update(self) -> Status:
        status = self._script.advance()
        self.feedback_message = self._script.error or f"moving home: {self._script.current}"
        return status


@register_skill
class SetAside(Skill):
    """Put the held item down clear of the work: in the ``set_aside`` place, or ``nearby`` on free table.

    For a wrongly grasped item (a cover, a distractor). ``nearby`` picks a spot seen empty, at least
    16 cm from the target, closest to the tool (less travel); without one, or without a set-aside
    place, the item goes to the table margin farthest from the target. Items set aside are spread out.
    With ``away_from``, the arm then looks down over the target's region and fuses the frame (where the
    item came from: :func:`_look_back`). SUCCESS once released and looked back (a look back out of reach
    is skipped); FAILURE when nothing is held, or when the item slips out of the jaws before the release.
    """

    NAME = "set_aside"
    PORTS = {
        "place": InputPort(str, "set_aside", doc="a place from world.places(), or 'nearby' (free table)"),
        "away_from": InputPort(TagEstimate | None, None, doc="the target's estimate: the item goes down away from it"),
        "release_height": InputPort(float, 0.12, doc="tool height above the place when the jaws open (m)"),
        "items_set_aside": _set_aside_count_port(),
    }

    def initialise(self) -> None:
        robot = self.ctx.robot
        self._script: MotionScript | None = None
        self._away: TagEstimate | None = None
        self._looking = False
        if robot.gripper_opening() < STILL_HOLDING:
            return
        away = self._away = self.get("away_from") if self.has("away_from") else None
        release_height = float(self.get("release_height"))
        spot = choose_set_aside_spot(
            self.ctx,
            str(self.get("place")),
            away.position if away is not None else None,
            _count(self, "items_set_aside"),
            release_height,
        )
        height = float(spot[2]) + release_height
        self._script = MotionScript(
            robot,
            release_steps(robot, spot, height, settle_ticks(self.ctx.world.control_period)),
            holding_until="release",
        )

    def update(self) -> Status:
        if self._script is None:
            self.feedback_message = "nothing is held (the jaws are closed)"
            return Status.FAILURE
        if self._looking:
            return _advance_look_back(self, self._script, "set aside")
        status = self._script.advance()
        if status == Status.FAILURE and (carry_on := _carry_on_if_hanging(self, self._script)) is not None:
            self._script, status = carry_on, Status.RUNNING
        self.feedback_message = self._script.error or f"setting aside: {self._script.current}"
        if status == Status.SUCCESS:
            self.ctx.metrics.add("items_set_aside")
            self.set("items_set_aside", _count(self, "items_set_aside") + 1)
            if self._away is not None:
                self._script, self._looking = _look_back(self, self._away.position[:2]), True
                return Status.RUNNING
        return status


@register_skill
class PlaceInBin(Skill):
    """Carry the held item to a named bin and release it; SUCCESS only when the tag's RF estimate reads inside.

    The check after the release is the reader's, not the robot's belief: a fused RF estimate of
    ``tag`` must lie inside the place's box (within ``margin``). FAILURE at once when the jaws lose
    the item on the way (they close on nothing), so a tree can retrieve it again; the grasp that held it
    (``report``, when bound) then joins ``tried``: it lifted the item but did not hold it, and an unchanged
    retry would take the same grasp again.
    """

    NAME = "place_in_bin"
    PORTS = {
        "tag": InputPort(str, doc="EPC of the held item's tag"),
        "place": InputPort(str, "bin", doc="name of a place from world.places()"),
        "release_height": InputPort(float, 0.14, doc="tool height above the bin's rim when the jaws open (m)"),
        "reads": InputPort(int, 5, doc="RF reads fused for the final check"),
        "margin": InputPort(float, 0.02, doc="tolerance around the bin's box for RF noise (m)"),
        "on_table": ON_TABLE,
        "report": InputPort(
            GraspReport,
            None,
            doc="the grasp that picked the item up (attempt_grasp's report); none: a slip is not remembered",
        ),
        "items_placed": OutputPort(
            int, doc="items placed so far (read back, written one higher): they spread over the bin", key="items_placed"
        ),
        "tried": OutputPort(
            dict,
            doc="attempt_grasp's tried grasps per target EPC: the report's grasp joins them when the item slips out",
            key="tried_grasps",
        ),
    }

    def initialise(self) -> None:
        self._script: MotionScript | None = None
        self._readings: TagReadings | None = None
        self._error = ""
        places = self.ctx.world.places()
        name = str(self.get("place"))
        if name not in places:
            self._error = f"no place '{name}'; the work cell has: {', '.join(sorted(places)) or 'none'}"
            return
        robot = self.ctx.robot
        if robot.gripper_opening() < STILL_HOLDING:
            self._error = "nothing is held (the jaws are closed)"
            self._remember_slip()
            return
        self._place = places[name]
        self._spot = spread_spot(self._place, _count(self, "items_placed"))
        # Carried to above the bin first; how low the item goes is decided there, on the branch the arm is on.
        self._over_bin = False
        self._yaw = tool_yaw(robot.tool_pose())  # the carry keeps it, and so does the way down
        steps = [*carry_steps(robot, self._spot), Pause(1, label="over the bin")]
        self._script = MotionScript(robot, steps, holding_until="over the bin")

    def update(self) -> Status:
        if self._script is None:
            self.feedback_message = self._error
            return Status.FAILURE
        if self._readings is None:
            status = self._script.advance()
            if status == Status.SUCCESS and not self._over_bin:
                self._over_bin = True
                self._script = MotionScript(self.ctx.robot, self._lowered(), holding_until="release")
                return Status.RUNNING
            if status != Status.SUCCESS:
                self.feedback_message = self._script.error or f"placing in '{self._place.name}': {self._script.current}"
                if self._script.slipped_during is not None:
                    self._remember_slip()
                return status
            reads = int(self.get("reads"))
            self._readings = TagReadings(str(self.get("tag")), reads, 3 * reads)
        self._readings.read(self.ctx.rfid)
        if not self._readings.complete:
            self.feedback_message = "reading the tag in the bin"
            return Status.RUNNING
        fused = self._readings.fused()
        if fused is None:
            self.feedback_message = self._readings.describe_miss()
            return Status.FAILURE
        p = fused.position
        where = f"'{fused.epc}' reads at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f})"
        if self._place.contains(p, float(self.get("margin")), below_floor=bool(self.get("on_table"))):
            self.ctx.metrics.add("items_placed")
            self.set("items_placed", _count(self, "items_placed") + 1)
            self.feedback_message = f"{where}: inside '{self._place.name}'"
            return Status.SUCCESS
        self.feedback_message = f"{where}: outside '{self._place.name}' at {np.round(self._place.center, 2).tolist()}"
        return Status.FAILURE

    def _lowered(self) -> list[Step]:
        """The way down into the bin, release and retreat, lowered only as far as the upper arm and forearm clear the
        bin's walls from where the carry left the arm (:func:`~rfgrasp_bt.motion.carry.release_height_clear_of`)."""
        robot = self.ctx.robot
        usual = float(self._place.center[2]) + float(self.get("release_height"))
        height = release_height_clear_of(robot, self._spot, usual, self._place)
        if height > usual:
            self.ctx.metrics.add("bin_releases_raised")
        return lowering_steps(self._spot, self._yaw, height, settle_ticks(self.ctx.world.control_period))

    def _remember_slip(self) -> None:
        """The grasp that lifted this item and lost it on the way joins the ``tried`` grasps (counted)."""
        from rfgrasp_bt.grasping.policy import TriedGrasp

        report = self.get("report") if self.has("report") else None
        if report is None or report.epc != str(self.get("tag")) or not report.holding:
            return
        self.ctx.metrics.add("carry_slips")
        remember_tried(
            self, report.epc, TriedGrasp(report.decision.position[:2].copy(), report.decision.rotation, slipped=True)
        )


#: A cover that slipped out of the jaws while being carried to the set-aside place or lowered there, at least this
#: far (m, in xy) from the target's estimate, is off the target: it fell on the way or where it was being put.
COVER_CLEAR_DISTANCE = 0.25
#: Tool height (m) over the set-aside spot at which a removed cover is let go.
_COVER_RELEASE = 0.12


@register_skill
class RemoveCover(Skill):
    """Take whatever lies on top of the target region (a cover, an item of the pile) off and set it aside.

    Looks down at the target's estimate and pinches, top-down with the jaws pre-shaped narrow, the highest thing
    near it (within ``radius``, else ``wider_radius``) that the fingers can come down beside (a cover's fold, an
    item; not a box's flat top: :func:`~rfgrasp_bt.grasping.top_surface.find_top_surface_grasp`), leaving out
    what lies within 3 cm of where earlier cover grasps of this target held nothing (``tried``); lifts, and asks the RF
    reader whether the target came up too. If the target tag follows the gripper with the jaws at least
    ``item_opening`` apart, what was grasped is the target itself, not a cover: FAILURE, still holding it, so a tree
    can fall back to ``tag_in_gripper``; with the jaws narrower (on a fold) the target came up in the cover, and both
    go down on free table nearby, where a retrieval finds the target by RF. Otherwise the item goes to the set-aside
    place, the arm looks back down at the target's region (:func:`_look_back`) and the skill succeeds. Jaws that
    read empty after the lift ask the wrist camera whether the cover hangs from them (a thin fold:
    :mod:`rfgrasp_bt.perception.hanging`). FAILURE too when the jaws close on nothing or a motion fails. Counts a
    grasp attempt. Only the first failure sets ``lifted_target``: a tree checks it before asking whether the target
    is held, so a failed motion never leads to a "held" verdict read off a stray RF estimate.
    """

    NAME = "remove_cover"
    PORTS = {
        "target": InputPort(TagEstimate, doc="the target tag's estimate (from locate_rfid)"),
        "radius": InputPort(float, 0.08, doc="search radius around the target for what to pinch (m)"),
        "wider_radius": InputPort(
            float, 0.12, doc="search radius (m) when nothing within radius can be pinched (a tall box beside it)"
        ),
        "grip_depth": InputPort(
            float, 0.012, doc="how far below the top surface the tool point closes (m); the fingertips reach 1 cm lower"
        ),
        "pre_openings": InputPort(
            list[float],
            [0.03, 0.045, 0.06, 0.08],
            doc="jaw openings on the way down, narrowest first: the narrowest whose fingers fit beside the fold",
        ),
        "place": InputPort(str, "set_aside", doc="where the cover goes: a place name, or 'nearby' (free table)"),
        "view_height": InputPort(float, 0.42, doc="tool height for the look-down view (m)"),
        "item_opening": InputPort(
            float,
            0.015,
            doc="jaw opening (m) below which the jaws hold a fold of the cover, not an item: a target that comes up "
            "with them this narrow came up in the cover, and goes down with it on free table nearby",
        ),
        "tried": OutputPort(
            dict,
            doc="cover grasps that held nothing, per target EPC (xy): a retry grasps the cover elsewhere",
            key="tried_cover_grasps",
        ),
        "items_set_aside": _set_aside_count_port(),
        "lifted_target": OutputPort(
            bool,
            doc="true when it failed because the grasped item is the target itself (still held): the one "
            "failure after which a tree may check tag_in_gripper; false otherwise",
            key="cover_lifted_target",
        ),
        "nothing_to_pinch": OutputPort(
            bool,
            doc="true when it failed because the look-down frame showed nothing the jaws can close around (a "
            "cover leaning steep on a box: a tree may drag_cover it); false otherwise",
            key="cover_nothing_to_pinch",
        ),
    }
    PRELOAD = ("rfgrasp_bt.perception.heightmap",)

    def initialise(self) -> None:
        target: TagEstimate = self.get("target")
        self._target = target
        self.set("lifted_target", False)
        self.set("nothing_to_pinch", False)
        self._phase = "look down"
        view_height = float(self.get("view_height"))
        self._script = MotionScript(self.ctx.robot, look_down_steps(self.ctx.robot, target.position[:2], view_height))
        self._readings: TagReadings | None = None
        self._grasp: GraspPrimitive | None = None
        self._job: Future[TopSurfaceGrasp | None] | None = None
        self._map: WorkspaceMap | None = None
        self._by_a_fold = False  # the pinch holds the cover by a fold the jaw opening cannot tell from nothing
        self._in_the_cover = False  # the target came up in the cover, which the jaws hold by a fold
        self._removed = ""  # how the cover came off, once it has

    def update(self) -> Status:
        if self._phase == "find":
            return self._plan_grasp()
        if self._phase == "grasp":
            return self._advance_grasp()
        if self._phase == "check":
            return self._check_target()
        if self._phase == "look back":
            return _advance_look_back(self, self._script, self._removed)
        status = self._script.advance()
        if status == Status.FAILURE and self._phase == "set aside" and (away := self._dropped_away()):
            return self._removed_look_back(f"cover removed: it slipped out of the jaws {away}")
        if (
            status == Status.FAILURE
            and self._phase == "set aside"
            and (carry_on := _carry_on_if_hanging(self, self._script)) is not None
        ):
            self._script, self._by_a_fold = carry_on, True
            return Status.RUNNING
        if status == Status.FAILURE:
            self.feedback_message = f"{self._phase}: {self._script.error}"
        elif status == Status.RUNNING:
            self.feedback_message = f"{self._phase}: {self._script.current}"
        elif self._phase == "look down":
            from rfgrasp_bt.perception.workspace_map import WorkspaceMap

            frame = self.ctx.capture()
            self._map = self.ctx.resource("workspace_map", WorkspaceMap)
            self._map.integrate(frame)
            reaches = arm_reaches(
                self.ctx.robot, self._map.obstacle_distance, wrist=True, seed=self.ctx.robot.joint_positions()
            )
            self._job = self.ctx.compute(self._find, frame, self._missed(), reaches)
            self._phase = "find"
            return self._plan_grasp()
        else:
            fold = " (held by a fold: the jaws read empty, the camera saw it hang)" if self._by_a_fold else ""
            wrapped = " nearby with the target in it (the jaws held a fold, the RF reads the target came up)"
            return self._removed_look_back(f"cover removed and set aside{fold}{wrapped if self._in_the_cover else ''}")
        return status

    def _removed_look_back(self, removed: str) -> Status:
        """The cover is off: count it, then look back at the target's region (:func:`_look_back`)."""
        self.ctx.metrics.add("covers_removed")
        self._removed, self._phase = removed, "look back"
        self._script = _look_back(self, self._target.position[:2])
        self.feedback_message = removed
        return Status.RUNNING

    def _dropped_away(self) -> str:
        """Where the cover fell, when it slipped out of the jaws as it was carried or lowered at the set-aside place,
        :data:`COVER_CLEAR_DISTANCE` or farther from the target ('' otherwise): it came off the target, so the task
        can go on to the target.

        A pinched cover keeps the jaws only a few mm apart and may slide out on the way; failing there would send
        the next cover grasp to whatever now stands highest near the target (stress soft_cover 829: it found nothing
        to pinch there, and the tries left went to drags of a cover no longer on the target).
        """
        steps = {"carry": "while being carried", "lower": "while being lowered at the set-aside place"}
        during = steps.get(self._script.slipped_during or "")
        if during is None:
            return ""
        away = float(np.linalg.norm(self.ctx.robot.tool_pose()[:2, 3] - self._target.position[:2]))
        if away < COVER_CLEAR_DISTANCE:
            return ""
        return f"{during}, {away:.2f} m from the target"

    def _find(
        self, frame: CameraFrame, missed: list[np.ndarray], reaches: Callable[[np.ndarray], bool]
    ) -> TopSurfaceGrasp | None:
        """What to pinch in the look-down frame: within ``radius``, else within ``wider_radius`` (in the worker),
        where the arm ``reaches`` down to it with its upper arm, forearm and wrist clear of the map at one half turn
        (the grasp skill may let the wrist graze a box's edge; a pinch has many spots to choose from)."""

        def arm_clear(point: np.ndarray, yaw: float) -> bool:
            return any(reaches(top_down_pose(point, yaw + turn)) for turn in (0.0, math.pi))

        for radius in (float(self.get("radius")), float(self.get("wider_radius"))):
            grasp = find_top_surface_grasp(
                frame,
                self._target.position,
                radius,
                missed,
                openings=[float(v) for v in self.get("pre_openings")],
                grip_depth=float(self.get("grip_depth")),
                reaches=arm_clear,
            )
            if grasp is not None:
                return grasp
        return None

    def _plan_grasp(self) -> Status:
        assert self._job is not None
        if not self._job.done():
            self.feedback_message = "looking for what to pinch (in the worker)"
            return Status.RUNNING
        job, self._job = self._job, None
        grasp = job.result()
        missed = self._missed()
        grip_depth = float(self.get("grip_depth"))
        if grasp is None:
            where = f" away from the {len(missed)} spot(s) that missed" if missed else ""
            self.feedback_message = f"nothing on top of the target region{where} that the jaws can close around"
            self.set("nothing_to_pinch", True)
            return Status.FAILURE
        x, y, top = (float(v) for v in grasp.position)
        grip_z = max(top - grip_depth, 0.01)
        point = np.array([x, y, grip_z])
        assert self._map is not None
        transit = arm_transit_height(self.ctx.robot, self._map.obstacle_distance, point, grasp.yaw, top + 0.10)
        self._grasp = GraspPrimitive(
            self.ctx.robot,
            point,
            grasp.yaw,
            self.ctx.world.control_period,
            approach_height=top + 0.10 - grip_z,
            transit_height=transit,
            lift_height=top + 0.15 - grip_z,
            held_opening=STILL_HOLDING,  # a cover pinched at its fold keeps the jaws only a few mm apart
            opening=grasp.opening,
            clearance=camera_clearance(grasp.heightmaps),
        )
        self._phase = "grasp"
        self.feedback_message = (
            f"pinching the top at ({x:.2f}, {y:.2f}, {top:.2f}), the best of {grasp.candidates} spots"
        )
        return Status.RUNNING

    def _advance_grasp(self) -> Status:
        """The grasp primitive (which takes the IK branch the descent can use, and the half turn of the
        wrist where the first has none); then whether the jaws hold something."""
        assert self._grasp is not None
        if self._grasp.tick():
            self.feedback_message = f"grasp: {self._grasp.phase}"
            return Status.RUNNING
        outcome = self._grasp.outcome
        assert outcome is not None
        if not outcome.reached:
            self._remember_miss()
            self.feedback_message = f"grasp: {outcome.reason}"
            return Status.FAILURE
        self.ctx.metrics.add("grasp_attempts")
        self._by_a_fold = not outcome.holding and outcome.failure == "nothing_held" and _hangs_from_the_jaws(self)
        if not outcome.holding and not self._by_a_fold:
            self.ctx.metrics.add(f"{GRASP_FAILURES_METRIC}/{outcome.failure}")
            self._remember_miss()
            self.feedback_message = f"the jaws closed on nothing ({outcome.reason}): the top surface was missed"
            return Status.FAILURE
        if self._by_a_fold:
            self.ctx.metrics.add("covers_held_by_a_fold")
        self.ctx.metrics.add("grasp_successes")
        self._phase = "check"
        self._readings = TagReadings(self._target.epc, 5, 15)
        return Status.RUNNING

    def _missed(self) -> list[np.ndarray]:
        """Where this target's earlier cover grasps held nothing (the ``tried`` port, read back)."""
        tried: dict[str, list[np.ndarray]] = self.get("tried") if self.has("tried") else {}
        return list(tried.get(self._target.epc, []))

    def _remember_miss(self) -> None:
        assert self._grasp is not None
        tried = dict(self.get("tried")) if self.has("tried") else {}
        tried[self._target.epc] = [*self._missed(), self._grasp.position[:2].copy()]
        self.set("tried", tried)

    def _check_target(self) -> Status:
        assert self._readings is not None
        self._readings.read(self.ctx.rfid)
        if not self._readings.complete:
            self.feedback_message = "checking whether the target came up"
            return Status.RUNNING
        fused = self._readings.fused()
        robot = self.ctx.robot
        came_up = fused is not None and tag_follows_tool(
            fused, robot.tool_pose()[:3, 3], reach=0.12, min_lift=0.08, before=self._target
        )
        if came_up and not self._by_a_fold and robot.gripper_opening() >= float(self.get("item_opening")):
            self.feedback_message = f"the grasped item is the target '{self._target.epc}' itself, not a cover"
            self.set("lifted_target", True)
            return Status.FAILURE
        self._in_the_cover = came_up  # on a fold: the target hangs in the cover (stress soft_cover 917)
        if came_up:
            self.ctx.metrics.add("targets_lifted_in_cover")
        count = _count(self, "items_set_aside")
        # The target in the cover goes down on free table nearby, in the workspace: the set-aside place may lie off
        # the table, where the retrieval cannot follow it (917: it fell there in the carry).
        place = "nearby" if came_up else str(self.get("place"))
        spot = choose_set_aside_spot(self.ctx, place, self._target.position, count, _COVER_RELEASE)
        settle = settle_ticks(self.ctx.world.control_period)
        steps = release_steps(robot, spot, float(spot[2]) + _COVER_RELEASE, settle)
        self._script = MotionScript(
            robot, steps, holding_until="release", held_opening=0.0 if self._by_a_fold else STILL_HOLDING
        )
        self._phase = "set aside"
        self.ctx.metrics.add("items_set_aside")
        self.set("items_set_aside", count + 1)
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        job = getattr(self, "_job", None)
        if job is not None:  # halted while the worker searches: its result is dropped
            job.cancel()
            self._job = None
        if self.halted(new_status) and self._grasp is not None and self._grasp.running:
            self.ctx.robot.stop()


#: Half size (m) of the look-down frame's height map a drag is planned in: the drag's start and end and the palm.
DRAG_MAP_HALF_SIZE = 0.4
#: A descent to the drag's start that stops this far (m) above it came down on something the map did not show.
DRAG_DESCENT_BLOCKED = 0.02


@register_skill
class DragCover(Skill):
    """Pull a cover that leans on a box off it, with the closed jaws, when there is nothing on it to pinch.

    Looks down at the target's estimate and plans, in that frame, a drag away from the tallest thing behind the
    target (:func:`~rfgrasp_bt.grasping.cover_drag.find_cover_drag`): the fingertips come down behind one of the
    cover's folds, on the near side of the target, and move ``length`` level over the table; the cover slides
    off the box, away from the target, where it lies flatter (a tree then pinches it with ``remove_cover``, or
    the target lies bare). Goes across at a height that clears the map, then straight down; FAILURE with the
    reason when no drag clears the map or the descent stops short of the fold. Not a grasp attempt.
    """

    NAME = "drag_cover"
    PORTS = {
        "target": InputPort(TagEstimate, doc="the target tag's estimate (from locate_rfid)"),
        "length": InputPort(float, DRAG_LENGTH, doc="how far the fingertips pull the cover (m)"),
        "view_height": InputPort(float, 0.42, doc="tool height for the look-down view the drag is planned in (m)"),
    }
    PRELOAD = ("rfgrasp_bt.perception.heightmap",)

    def initialise(self) -> None:
        self._target: TagEstimate = self.get("target")
        view = look_down_steps(self.ctx.robot, self._target.position[:2], float(self.get("view_height")))
        self._script = MotionScript(self.ctx.robot, view)
        self._phase = "look down"
        self._job: Future[CoverDrag | str] | None = None
        self._map: WorkspaceMap | None = None
        self._drag: CoverDrag | None = None

    def update(self) -> Status:
        if self._phase == "plan":
            return self._plan()
        status = self._script.advance()
        if status == Status.RUNNING:
            self.feedback_message = f"{self._phase}: {self._script.current}"
            return status
        if status == Status.FAILURE:
            self.feedback_message = f"{self._phase}: {self._script.error}"
            return status
        if self._phase == "look down":
            return self._start_plan()
        if self._phase == "down":
            return self._pull()
        assert self._drag is not None
        self.ctx.metrics.add("covers_dragged")
        self.feedback_message = (
            f"pulled the cover {float(self.get('length')):.2f} m off what it leans on ({self._drag.anchor:.2f} m high)"
        )
        return Status.SUCCESS

    def _start_plan(self) -> Status:
        from rfgrasp_bt.perception.workspace_map import WorkspaceMap

        frame = self.ctx.capture()
        self._map = self.ctx.resource("workspace_map", WorkspaceMap)
        self._map.integrate(frame)
        robot = self.ctx.robot
        reaches = arm_reaches(robot, self._map.obstacle_distance, seed=robot.joint_positions())
        self._job = self.ctx.compute(self._find, frame, self._map.heightmaps(), reaches)
        self._phase = "plan"
        return self._plan()

    def _find(self, frame: CameraFrame, fused: HeightMaps, reaches: Callable[[np.ndarray], bool]) -> CoverDrag | str:
        """The drag in the look-down frame, or why there is none (in the worker). Where that frame did not see the
        way (the table beyond the cover, behind the box it leans on or outside the view), the fused map's earlier
        frames tell (stress soft_cover seed 816: no drag, every grasp refused under the cover)."""
        heightmaps = local_heightmaps(frame, self._target.position, DRAG_MAP_HALF_SIZE).filled_from(fused)
        return find_cover_drag(heightmaps, self._target.position[:2], reaches, float(self.get("length")))

    def _plan(self) -> Status:
        """RUNNING until the drag is planned; then the jaws close, the tool goes across above the start (at a
        height that clears the map and lets the arm's links clear it) and straight down onto the cover."""
        assert self._job is not None and self._map is not None
        if not self._job.done():
            self.feedback_message = "planning a drag off what the cover leans on (in the worker)"
            return Status.RUNNING
        job, self._job = self._job, None
        drag = job.result()
        if isinstance(drag, str):
            self.feedback_message = f"no drag pulls the cover off: {drag}"
            return Status.FAILURE
        self._drag = drag
        robot = self.ctx.robot
        start = tuple(float(v) for v in drag.start)
        across = transit_height(self._map.cautious_heightmaps(), robot.tool_pose()[:2, 3], drag.start)
        height = max(across, start[2] + APPROACH_HEIGHT)
        height = arm_transit_height(robot, self._map.obstacle_distance, drag.start, drag.yaw, height)
        settle = settle_ticks(self.ctx.world.control_period)
        self._script = MotionScript(
            robot,
            [
                GripperMove(0.0, label="close the jaws", give_up_ticks=4 * settle),
                ToolMove(
                    (start[0], start[1], height), drag.yaw, linear=True, label="over the fold", joint_fallback=True
                ),
                ToolMove(start, drag.yaw, linear=True, label="down behind the fold", give_up_ticks=7 * settle),
            ],
        )
        self._phase = "down"
        self.feedback_message = f"dragging from ({start[0]:.2f}, {start[1]:.2f}, {start[2]:.2f}): going down"
        return Status.RUNNING

    def _pull(self) -> Status:
        """The fingertips are on the cover: pull level to the drag's end, then lift and open the jaws."""
        assert self._drag is not None
        robot = self.ctx.robot
        short = float(robot.tool_pose()[2, 3] - self._drag.start[2])
        if short > DRAG_DESCENT_BLOCKED:
            self.feedback_message = f"the descent stopped {100 * short:.0f} cm above the fold: something is in the way"
            return Status.FAILURE
        end = tuple(float(v) for v in self._drag.end)
        settle = settle_ticks(self.ctx.world.control_period)
        self._script = MotionScript(
            robot,
            [
                ToolMove(end, self._drag.yaw, linear=True, label="pull", give_up_ticks=12 * settle),
                ToolMove(
                    (end[0], end[1], end[2] + 0.15), self._drag.yaw, linear=True, label="lift", joint_fallback=True
                ),
                GripperMove(GRIPPER_OPEN, label="open the jaws", give_up_ticks=4 * settle),
            ],
        )
        self._phase = "pull"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        job = getattr(self, "_job", None)
        if job is not None:  # halted while the worker plans: its result is dropped
            job.cancel()
            self._job = None
        if self.halted(new_status) and getattr(self, "_phase", "plan") in ("look down", "down", "pull"):
            self.ctx.robot.stop()

"""The top-down parallel-jaw grasp primitive, advanced one control tick at a time.

open -> rise (straight up to the transit height, when the tool is lower) -> approach (straight line,
level, to above the grasp point, jaws open; a joint move where the line would not end on the IK branch the
descent can use) -> turn (only where the grasp needs the other wrist configuration, :mod:`.wrist`: a joint
move into it above the grasp) -> descend (straight line) -> close -> lift (straight line) -> done. The
transit height clears what the map shows between the tool and the grasp, so the arm never sweeps through an
occluder on the way in; an approach that still ends short of the grasp (stopped by something the map missed)
ends the attempt there, as does a straight descent that something pushes off its line (:data:`DESCENT_DEFLECTION`),
unless the grasp, pushed on that way, still clears the map (loose clutter sliding aside, no wall beside it).
Everything goes through :class:`rfgrasp_bt.interfaces.Robot`;
:meth:`GraspPrimitive.tick` never blocks: it issues the next command once the previous motion has
settled and returns whether the primitive is still running. A phase that does not settle within its
time budget (:data:`PHASE_TIMEOUTS`: a descent stalled on something, an arm tracking a load) is
stopped where it is and the next phase starts from there, as a force-limited controller would.
Whether something is held is read from the jaw opening after the lift: a closed gripper has (nearly)
zero opening, a held object keeps it apart.

A parallel-jaw grasp at yaw theta and theta + pi is the same grasp, but the wrist camera sits beside the
gripper, so the two put it on opposite sides. Given a ``clearance`` query (the fused map's
``obstacle_distance``), the primitive takes the half turn whose camera (and its mount) stays farther from
mapped obstacles at the descent pose (the palm is on the turning axis, the same for both); without one,
or when both are equally clear, the one nearest the tool's current yaw (the least wrist travel).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..ik.lines import line_joints
from ..interfaces import Robot
from ..kinematics import CAMERA_BODY_SIZE, UR5E, ArmModel
from .gripper import GRIPPER_OPEN, HELD_AFTER_LIFT
from .links import WAY_SAMPLES
from .moves import short_joint_move
from .poses import joint_step, top_down_pose, yaw_near
from .wrist import WristTurn

__all__ = [
    "GRASP_FAILURES",
    "APPROACH_BLOCKED",
    "APPROACH_HEIGHT",
    "DESCENT_BLOCKED",
    "DESCENT_DEFLECTION",
    "DESCENT_DEFLECTION_LIMIT",
    "PUSH_MARGIN",
    "JAWS_FORCED",
    "MAX_DESCEND_JOINT_STEP",
    "PHASE_TIMEOUTS",
    "GraspOutcome",
    "GraspPrimitive",
    "clearer_half_turn",
    "wrist_points",
    "camera_body_ends",
]

#: How high (m) above the grasp point the descent starts, at the least.
APPROACH_HEIGHT = 0.12
#: Largest joint rotation (rad) of a descend that cannot go in a straight line (see ``_descend``): a 12 cm
#: descent turns the shoulder and wrist about 0.65 rad; a change of IK branch turns them 1.5 rad or more.
MAX_DESCEND_JOINT_STEP = 1.0
#: A descent that ends this far (m) above the grasp point was stopped by something in the way (a box top,
#: a divider under a finger): closing there grasps nothing and pressing on strikes it again.
DESCENT_BLOCKED = 0.03
#: A straight descent whose tool is pushed this far (m) off its line has a finger on something that does not give
#: way: the arm yields sideways, toward whatever stands beside the grasp (stress single_target 769, 761, multi_pile
#: 776: a finger on an item beside a divider or an open box pushed the tool 12-21 mm, into the wall). A UR arm would
#: stop on the force; so does this. A finger that lands on loose clutter and pushes it aside moves the tool 6-10 mm,
#: on grasps that then lift the target (the grasp environment's search scenes): 6 mm aborted those too.
DESCENT_DEFLECTION = 0.012
#: Given a ``pushed_clear`` check, a descent pushed past :data:`DESCENT_DEFLECTION` goes on while the grasp pushed
#: :data:`PUSH_MARGIN` (m) farther along the same direction still clears the map (clutter sliding aside, no wall beside
#: it: stress single_target 818, soft_cover 783, grasps that then lifted the target), checked again each time the
#: push grows by half the margin or turns by more than :data:`PUSH_TURN` (rad); and stops once pushed farther than
#: :data:`DESCENT_DEFLECTION_LIMIT` (m), where the fingers no longer straddle what the grasp was aimed at
#: (single_target 806, multi_pile 800: pushed 27-29 mm, then lifted the target).
PUSH_MARGIN = 0.01
PUSH_TURN = math.pi / 6
DESCENT_DEFLECTION_LIMIT = 0.05
#: A descent that fell less than STALL_DROP (m) over STALL_SECONDS has stopped on something.
STALL_DROP = 0.002
STALL_SECONDS = 0.4
#: A wrist turn whose joints turned less than TURN_STALL (rad, the largest joint's turn) over STALL_SECONDS, more than
#: twice that short of its end, is held by something: the arm turns about 0.4 rad in that time from rest (stress
#: soft_cover 1007: a finger on a box's side the map put 2 cm off, the wrist creeping 0.02 rad per 0.4 s, pressed
#: on for 80 ticks until the phase's timeout).
TURN_STALL = 0.05
#: An approach that ends this far (m) from the pose above the grasp was stopped on the way (a wall the
#: map put lower than it is): descending from there would come down on it.
APPROACH_BLOCKED = 0.02
#: Jaws that end wider than fully open (m, beyond GRIPPER_OPEN) are forced apart by a wall between them.
JAWS_FORCED = 0.002
#: Seconds each phase may take before the primitive moves on from wherever the robot is.
PHASE_TIMEOUTS = {"open": 2.0, "rise": 3.0, "approach": 6.0, "turn": 6.0, "descend": 4.0, "close": 2.0, "lift": 3.0}
#: Why a grasp held nothing (:attr:`GraspOutcome.failure`), in the order the primitive can meet them.
GRASP_FAILURES = (
    "unreachable",
    "approach_blocked",
    "descent_blocked",
    "descent_deflected",
    "lift_stalled",
    "jaws_forced",
    "nothing_held",
)


@dataclass
class GraspOutcome:
    """What the primitive did: ``holding`` is True when the jaws stayed apart after the lift."""

    holding: bool
    opening: float
    reason: str
    grasp_position: np.ndarray
    yaw: float
    tool_lift_start: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tool_lift_end: np.ndarray = field(default_factory=lambda: np.zeros(3))
    #: False when the arm could not get to the grasp (no IK solution): nothing was tried there.
    reached: bool = True
    #: Why nothing is held, one of :data:`GRASP_FAILURES` ('' when holding): what a bench counts, where
    #: ``reason`` is for a person.
    failure: str = ""


class GraspPrimitive:
    """One grasp attempt at a world point and jaw yaw."""

    PHASES = ("open", "rise", "approach", "turn", "descend", "close", "lift", "done")

    def __init__(
        self,
        robot: Robot,
        position: np.ndarray,
        yaw: float,
        control_period: float,
        approach_height: float = APPROACH_HEIGHT,
        lift_height: float = 0.15,
        held_opening: float = HELD_AFTER_LIFT,
        clearance: Callable[[np.ndarray], np.ndarray] | None = None,
        transit_height: float | None = None,
        arm: ArmModel = UR5E,
        opening: float = GRIPPER_OPEN,
        wrist_turn: Callable[[np.ndarray, float, float], WristTurn | None] | None = None,
        half_turns: tuple[float, ...] = (0.0, math.pi),
        pushed_clear: Callable[[np.ndarray, float], bool] | None = None,
    ) -> None:
        """``transit_height``: the world z the tool keeps while it moves across to the grasp (at least
        ``approach_height`` above the grasp point); None for just that. ``opening``: the jaw opening on the
        way down (narrower than full to pass between the folds of a cover). ``wrist_turn``: (position, yaw,
        lowest height above it) -> the turn into the other wrist configuration the grasp needs, or None
        (:func:`.wrist.wrist_turn` over the map); asked once the half turn and the approach height are set.
        ``half_turns``: the turns of ``yaw`` (0, pi) the grasp may take, the others left out by a check the
        primitive cannot make (:func:`~rfgrasp_bt.grasping.clearance.clear_half_turns`: the wrist camera over a box
        whose top the height map shows and no voxel does; stress single_target seed 483). ``pushed_clear``:
        (grasp position, yaw) -> whether the palm and the open fingers clear the map there
        (:func:`~rfgrasp_bt.grasping.clearance.pushed_grasp_clear`), asked where a descent is pushed aside; without
        it every push past :data:`DESCENT_DEFLECTION` stops the descent."""
        self.robot = robot
        self._decided_at = robot.joint_positions()  # where a grasp check solved the grasp's IK from (see _approach)
        self.position = np.asarray(position, dtype=float)
        self._allowed_yaws = [float(yaw) + turn for turn in half_turns]
        self.yaw = yaw_near(float(yaw), robot.tool_pose())
        if clearance is not None and len(half_turns) > 1:
            self.yaw = clearer_half_turn(self.position, self.yaw, clearance, arm)
        if not self._allowed(self.yaw):
            self.yaw += math.pi
        self.approach_height = approach_height
        if transit_height is not None:
            self.approach_height = max(approach_height, transit_height - float(self.position[2]))
        self.turn = None if wrist_turn is None else wrist_turn(self.position, self.yaw, self.approach_height)
        if self.turn is not None:
            self.approach_height = max(self.approach_height, self.turn.height)
        self.lift_height = lift_height
        self.held_opening = held_opening
        self.opening = opening
        self.max_phase_ticks = {phase: max(1, round(t / control_period)) for phase, t in PHASE_TIMEOUTS.items()}
        self._stall_ticks = max(1, round(STALL_SECONDS / control_period))
        self._heights: list[float] = []  # tool heights of the current descent, one per tick
        self._turn_joints: list[np.ndarray] = []  # joints during the wrist turn, one per tick
        self._turn_goal: np.ndarray | None = None
        self._descent_line: tuple[np.ndarray, np.ndarray] | None = None  # tool xy at its ends; None: a joint move
        self._pushed_clear = pushed_clear
        self._cleared_push: np.ndarray | None = None  # the farthest push (m, xy) last found clear
        self.phase = "open"
        self._phase_ticks = 0
        self._commanded = False
        self._flipped = False
        self._then_down: np.ndarray | None = None  # the approach's straight way down after a branch change above
        self._lift_start = np.zeros(3)
        self.outcome: GraspOutcome | None = None

    @property
    def running(self) -> bool:
        return self.outcome is None

    def _pose(self, height_above: float) -> np.ndarray:
        return top_down_pose(self.position + np.array([0.0, 0.0, height_above]), self.yaw)

    def _lift_stalled(self) -> bool:
        """Whether the tool rose less than half the lift: the jaws closed on a box wall or a divider, which
        holds them apart as an item would, but does not come up."""
        start, goal = float(self._lift_start[2]), float(self.position[2]) + self.lift_height
        return float(self.robot.tool_pose()[2, 3]) < start + 0.5 * (goal - start)

    def _push(self) -> np.ndarray:
        """The tool's xy offset (m) from the straight descent's line (zero outside a straight descent)."""
        if self.phase != "descend" or self._descent_line is None:
            return np.zeros(2)
        start, end = self._descent_line
        tool = self.robot.tool_pose()[:2, 3]
        span = end - start
        along = float(np.clip(np.dot(tool - start, span) / max(float(np.dot(span, span)), 1e-12), 0.0, 1.0))
        return tool - (start + along * span)

    def _push_stops(self, push: np.ndarray) -> bool:
        """Whether a descent pushed by ``push`` (m, xy) must stop: past :data:`DESCENT_DEFLECTION` with no
        ``pushed_clear`` check, past :data:`DESCENT_DEFLECTION_LIMIT`, or where the grasp pushed
        :data:`PUSH_MARGIN` farther along the push no longer clears the map."""
        aside = float(np.linalg.norm(push))
        if aside <= DESCENT_DEFLECTION:
            return False
        if self._pushed_clear is None or aside > DESCENT_DEFLECTION_LIMIT:
            return True
        direction = push / aside
        if self._cleared_push is not None:
            cleared = float(np.linalg.norm(self._cleared_push))
            turn = float(np.dot(direction, self._cleared_push)) / cleared
            if aside + PUSH_MARGIN / 2 <= cleared and turn >= math.cos(PUSH_TURN):
                return False
        reach = (aside + PUSH_MARGIN) * direction
        pushed = self.position.copy()
        pushed[:2] += reach
        if not self._pushed_clear(pushed, self.yaw):
            return True
        self._cleared_push = reach
        return False

    def _descent_stalled(self) -> bool:
        """Whether a descent has stopped going down (a finger on a box top): over the last
        :data:`STALL_SECONDS` the tool fell less than :data:`STALL_DROP`. Pressing on until the phase
        timeout only strikes the obstacle again."""
        if self.phase != "descend":
            return False
        self._heights.append(float(self.robot.tool_pose()[2, 3]))
        window = self._stall_ticks
        return len(self._heights) > window and self._heights[-1 - window] - self._heights[-1] < STALL_DROP

    def _turn_stalled(self) -> bool:
        """Whether the wrist turn is held short of its end: over the last :data:`STALL_SECONDS` its joints turned
        less than :data:`TURN_STALL`, more than twice that from the end. Pressing on only pushes harder."""
        if self.phase != "turn" or self._turn_goal is None:
            return False
        q = self.robot.joint_positions()
        self._turn_joints.append(q)
        window = self._stall_ticks
        if len(self._turn_joints) <= window or joint_step(q, self._turn_goal) <= 2 * TURN_STALL:
            return False
        return joint_step(q, self._turn_joints[-1 - window]) < TURN_STALL

    def _finish(self, reason: str, failure: str = "", reached: bool = True) -> None:
        """End the attempt; ``failure`` (one of :data:`GRASP_FAILURES`) for a grasp that ended before its lift."""
        opening = float(self.robot.gripper_opening())
        if reason == "lifted" and opening > GRIPPER_OPEN + JAWS_FORCED:
            reason = f"the jaws are forced {1000 * opening:.0f} mm apart: they closed on a wall, not an item"
            failure = "jaws_forced"
        holding = reason == "lifted" and opening > self.held_opening
        if reason == "lifted" and not holding:
            failure = "nothing_held"
        self.outcome = GraspOutcome(
            holding=holding,
            opening=opening,
            reason=reason if holding or reason != "lifted" else "nothing held",
            grasp_position=self.position.copy(),
            yaw=self.yaw,
            tool_lift_start=self._lift_start,
            tool_lift_end=self.robot.tool_pose()[:3, 3].copy(),
            reached=reached,
            failure=failure,
        )
        self.phase = "done"

    def _command(self) -> bool:
        """Issue the current phase's command; False when the pose is unreachable."""
        if self.phase == "open":
            self.robot.command_gripper(self.opening)
        elif self.phase == "rise":
            pose = self.robot.tool_pose()
            pose[2, 3] = max(float(pose[2, 3]), float(self.position[2]) + self.approach_height)
            self.robot.command_tool_pose(pose, linear=True)  # no straight way up: approach from here
            return True
        elif self.phase == "approach":
            return self._approach()
        elif self.phase == "turn":
            assert self.turn is not None  # the phase is skipped without one
            q = self.robot.solve_ik(self._pose(self.approach_height), seed=self.turn.joints)
            if q is None:
                return False
            self.robot.command_joints(q)
            self._turn_goal = q
        elif self.phase == "descend":
            return self._descend()
        elif self.phase == "close":
            self.robot.command_gripper(0.0)
        elif self.phase == "lift":
            self._lift_start = self.robot.tool_pose()[:3, 3].copy()
            return self.robot.command_tool_pose(self._pose(self.lift_height), linear=True)
        return True

    def _approach(self) -> bool:
        """Level to above the grasp, arriving on an IK branch the descent can use.

        The branch comes from the grasp pose itself (solved first, then the pose above it seeded from
        that): a straight line keeps the branch the arm is on, which may reach the pose above but not the
        one below (an arm folded back over its base), and every retry would then end the same way. The
        line is taken when it ends on that branch (:func:`~rfgrasp_bt.ik.lines.line_joints`: the branch the robot
        follows along it), a joint move to it otherwise: where the tool stands higher than the pose above, the joint
        move changes branch over the grasp at the tool's height and a straight line then comes down, since a joint
        move that also descends swings the open fingers low on its way (stress prioritized_sorting 730: the wrist
        flipped during a 28 cm descent and a finger struck a box's top edge). The grasp pose's IK starts
        from where the arm stood when the primitive was made, as a grasp check's does (``arm_reaches``): the
        rise may take the arm where IK lands on another branch (stress single_target seed 417: the base
        turned 2.3 rad and the elbow over, and the wrist came down on the box the checked branch cleared).
        """
        above = self._pose(self.approach_height)
        q_grasp = self.robot.solve_ik(self._pose(0.0), seed=self._decided_at)
        q_above = None if q_grasp is None else self.robot.solve_ik(above, seed=q_grasp)
        if q_above is None:
            return False
        here = self.robot.tool_pose()
        line = line_joints(self.robot.solve_ik, here, above, self.robot.joint_positions(), WAY_SAMPLES)
        on_branch = line is not None and joint_step(line[-1], q_above) <= MAX_DESCEND_JOINT_STEP
        if on_branch and self.robot.command_tool_pose(above, linear=True):
            return True
        high = above.copy()
        high[2, 3] = max(float(here[2, 3]), float(above[2, 3]))
        q_high = self.robot.solve_ik(high, seed=q_above)
        down = None if q_high is None else line_joints(self.robot.solve_ik, high, above, q_high, WAY_SAMPLES)
        if high[2, 3] > above[2, 3] and down is not None and joint_step(down[-1], q_above) <= MAX_DESCEND_JOINT_STEP:
            assert q_high is not None
            self.robot.command_joints(q_high)
            self._then_down = above
            return True
        self.robot.command_joints(q_above)
        return True

    def _allowed(self, yaw: float) -> bool:
        """Whether ``yaw`` puts the wrist camera on the side of one of the half turns the grasp may take."""
        return any(math.cos(yaw - allowed) > 0.5 for allowed in self._allowed_yaws)

    def _descend(self) -> bool:
        """Straight down to the grasp; where the line has no IK all the way (a wrist near a limit), a short
        joint move that keeps the arm on its branch (no joint turns more than ``MAX_DESCEND_JOINT_STEP``)."""
        start = self.robot.tool_pose()[:2, 3].copy()
        if self.robot.command_tool_pose(self._pose(0.0), linear=True):
            self._descent_line = (start, self.position[:2].copy())
            return True
        self._descent_line = None  # a joint move's tool leaves the vertical: nothing to hold it to
        return short_joint_move(self.robot, self._pose(0.0), MAX_DESCEND_JOINT_STEP)

    def tick(self) -> bool:
        """Advance by one control period's worth of decisions; True while still running."""
        if self.outcome is not None:
            return False
        if not self._commanded:
            if not self._command():
                if (
                    self.phase in ("approach", "turn", "descend")
                    and not self._flipped
                    and self._allowed(self.yaw + math.pi)
                ):
                    # The same grasp with the wrist turned half a turn may be reachable.
                    self._flipped = True
                    self.yaw += math.pi
                    self.phase = "approach"
                    return True
                self._finish(f"no IK solution for the {self.phase} pose", "unreachable", reached=False)
                return False
            self._commanded = True
            self._phase_ticks = 0
            self._heights.clear()
            self._turn_joints.clear()
            return True
        self._phase_ticks += 1
        if self._push_stops(push := self._push()):
            self.robot.stop()
            self._finish(
                f"the descent was pushed {1000 * float(np.linalg.norm(push)):.0f} mm aside: a finger came down on "
                "something that holds",
                "descent_deflected",
            )
            return False
        settled = self.robot.motion_done()
        in_time = self._phase_ticks < self.max_phase_ticks[self.phase]
        if not settled and in_time and not (self._descent_stalled() or self._turn_stalled()):
            return True
        if not settled and self.phase in ("open", "rise", "approach", "turn", "descend"):
            # Carry on from where the arm is. Not once the jaws have closed: Robot.stop() also holds
            # the fingers where they are, which would stop them squeezing what they hold.
            self.robot.stop()
        if self.phase == "approach" and settled and self._then_down is not None:
            pose, self._then_down = self._then_down, None
            if self.robot.command_tool_pose(pose, linear=True):  # the approach's way down, on the new branch
                self._phase_ticks = 0
                return True
        if self.phase in ("approach", "turn"):  # a turn stopped half way leaves the tool off the pose above too
            short = float(np.linalg.norm(self.robot.tool_pose()[:3, 3] - self._pose(self.approach_height)[:3, 3]))
            if short > APPROACH_BLOCKED:
                self._finish(
                    f"the approach stopped {100 * short:.0f} cm short of the grasp: something is in the way",
                    "approach_blocked",
                )
                return False
        if self.phase == "descend":
            above = float(self.robot.tool_pose()[2, 3] - self.position[2])
            if above > DESCENT_BLOCKED:
                self._finish(
                    f"the descent stopped {100 * above:.0f} cm above the grasp: something is in the way",
                    "descent_blocked",
                )
                return False
        following = self.PHASES[self.PHASES.index(self.phase) + 1]
        if following == "turn" and self.turn is None:
            following = "descend"
        if following == "done":
            if self._lift_stalled():
                self.robot.stop()
                self.robot.command_gripper(GRIPPER_OPEN)
                self._finish("the lift stalled: the jaws hold something fixed", "lift_stalled")
            else:
                self._finish("lifted")
            return False
        self.phase = following
        self._commanded = False
        return True


def wrist_points(position: np.ndarray, yaw: float, arm: ArmModel) -> np.ndarray:
    """World points (2, 3) of the camera mount's midpoint and the camera with the tool at ``position``, ``yaw``.

    The palm and fingers lie on the axis the half turn spins about, so only the off-axis camera tells
    the two half turns apart.
    """
    flange = top_down_pose(position, yaw) @ np.linalg.inv(arm.flange_to_tool)
    camera = (flange @ arm.flange_to_camera)[:3, 3]
    return np.stack([0.5 * (flange[:3, 3] + camera), camera])


def camera_body_ends(position: np.ndarray, yaw: float, arm: ArmModel) -> np.ndarray:
    """World points (2, 3) of the wrist camera housing's two ends with the tool at ``position``, ``yaw``: on its long
    axis, which lies across the camera's offset from the tool axis, level with the lens. The housing is 9.9 cm long;
    a check of a circle round the camera misses its ends (stress single_target seed 483: an end 4.2 cm from the centre
    struck a box)."""
    camera = top_down_pose(position, yaw) @ np.linalg.inv(arm.flange_to_tool) @ arm.flange_to_camera
    half = CAMERA_BODY_SIZE[0] / 2
    return np.stack([camera[:3, 3] + side * half * camera[:3, 0] for side in (1.0, -1.0)])


def clearer_half_turn(
    position: np.ndarray,
    yaw: float,
    clearance: Callable[[np.ndarray], np.ndarray],
    arm: ArmModel = UR5E,
    tie: float = 0.01,
) -> float:
    """``yaw`` or ``yaw + pi``: the one whose wrist camera is farther from obstacles with the tool at ``position``.

    ``clearance`` maps world points (N, 3) to obstacle distances. Within ``tie`` (one map voxel) of each
    other the two count as equal and ``yaw`` is kept.
    """
    flipped = yaw + math.pi
    kept_clearance = float(np.min(clearance(wrist_points(position, yaw, arm))))
    flipped_clearance = float(np.min(clearance(wrist_points(position, flipped, arm))))
    return flipped if flipped_clearance > kept_clearance + tie else yaw

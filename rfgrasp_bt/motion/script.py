"""Motion scripts: short lists of steps (top-down tool moves, gripper commands, pauses) run without blocking.

:class:`MotionScript` issues one command at a time and the next when the robot reports the last one
settled, so a skill's ``update()`` calls :meth:`MotionScript.advance` once per tick and never blocks.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from py_trees.common import Status

from ..interfaces import Robot
from .gripper import STILL_HOLDING
from .moves import move_straight_or_joint
from .poses import top_down_pose

__all__ = [
    "BLOCKED_DISTANCE",
    "BLOCKED_SHIFT",
    "BLOCKED_TICKS",
    "BLOCKED_TURN",
    "MAX_STEP_TICKS",
    "ToolMove",
    "GripperMove",
    "Pause",
    "Step",
    "MotionScript",
    "settle_ticks",
]

#: Ticks (at the world's control period) one motion step may take before the script gives up.
MAX_STEP_TICKS = 400
#: A tool move whose tool moved less than BLOCKED_SHIFT (m) and turned less than BLOCKED_TURN (rad) over BLOCKED_TICKS
#: ticks before the move settled has stopped on something: the script stops the arm where it stands. Within
#: BLOCKED_DISTANCE (m) of the step's end the step is done (a link rests on something the map does not show, and
#: pressing on only strikes it again: stress soft_cover 778, the upper arm on a box beside the base no frame had seen,
#: 0.01 rad short of the view, pressed for 400 ticks on each of three tries, 21 contacts); farther from it the step
#: fails at once.
BLOCKED_TICKS = 10
BLOCKED_SHIFT = 0.001
BLOCKED_TURN = 0.005
BLOCKED_DISTANCE = 0.02


@dataclass(frozen=True)
class ToolMove:
    """Move the tool to a top-down pose; ``linear`` for straight Cartesian lines near objects."""

    position: tuple[float, float, float]
    yaw: float = 0.0
    linear: bool = False
    label: str = "move"
    #: A descent onto clutter may stall: after this many ticks stop where the tool is and carry on.
    give_up_ticks: int | None = None
    #: When the straight line has no IK solution all along (near the base), move in joint space instead.
    joint_fallback: bool = False


@dataclass(frozen=True)
class GripperMove:
    opening: float
    label: str = "gripper"
    #: Closing on an item may never settle exactly: after this many ticks carry on.
    give_up_ticks: int | None = None


@dataclass(frozen=True)
class Pause:
    """Hold still for some ticks (a released item falls and settles)."""

    ticks: int
    label: str = "pause"


Step = ToolMove | GripperMove | Pause


def settle_ticks(period: float, seconds: float = 0.6) -> int:
    """Ticks of ``period`` covering ``seconds`` (at least one): how long a step waits for things to settle."""
    return max(1, math.ceil(seconds / max(period, 1e-3)))


class MotionScript:
    """Runs motion steps one after another without blocking: call :meth:`advance` once per tick.

    With ``holding_until`` (a step's label), the script carries an item up to that step: it fails as
    soon as the jaws close on nothing (an opening under ``held_opening``), rather than finishing the motion
    with empty hands. ``held_opening`` 0: no such check (a cover held by a thin fold closes the jaws to
    within a millimetre, which the opening cannot tell from empty jaws).
    """

    def __init__(
        self, robot: Robot, steps: list[Step], holding_until: str | None = None, held_opening: float = STILL_HOLDING
    ) -> None:
        self.robot = robot
        self.steps = list(steps)
        self.index = 0
        self.error = ""
        #: The label of the step during which a carried item slipped out of the jaws (None while held).
        self.slipped_during: str | None = None
        self._started = False
        self._ticks = 0
        self._tool_poses: deque[np.ndarray] = deque(maxlen=BLOCKED_TICKS + 1)  # the current tool move's last poses
        self._held_opening = held_opening
        labels = [step.label for step in self.steps]
        self._holding_steps = labels.index(holding_until) if holding_until in labels else 0

    @property
    def current(self) -> str:
        return self.steps[self.index].label if self.index < len(self.steps) else "done"

    def advance(self) -> Status:
        """RUNNING while steps remain, SUCCESS when all are done, FAILURE (with :attr:`error`) when one fails."""
        while self.index < len(self.steps):
            step = self.steps[self.index]
            # held_opening 0 checks nothing: closed jaws read a hair below 0 (-1e-8 m in the simulator)
            holding = self._held_opening > 0.0 and self.index < self._holding_steps
            if holding and self.robot.gripper_opening() < self._held_opening:
                self.slipped_during = step.label
                self.error = f"the held item slipped out of the jaws during '{step.label}'"
                return Status.FAILURE
            if not self._started:
                if not self._start(step):
                    return Status.FAILURE
                self._started, self._ticks = True, 0
                self._tool_poses.clear()
                return Status.RUNNING
            self._ticks += 1
            done = self._ticks >= step.ticks if isinstance(step, Pause) else self.robot.motion_done()
            give_up = None if isinstance(step, Pause) else step.give_up_ticks
            if not done and give_up is not None and self._ticks >= give_up:
                self.robot.stop()
                done = True
            if not done and isinstance(step, ToolMove) and give_up is None and self._stopped():
                self.robot.stop()
                short = float(np.linalg.norm(self.robot.tool_pose()[:3, 3] - np.asarray(step.position)))
                if short > BLOCKED_DISTANCE:
                    self.error = (
                        f"step '{step.label}' blocked {100 * short:.0f} cm short of its end: the arm stopped "
                        "moving (a link on something the map does not show)"
                    )
                    return Status.FAILURE
                done = True
            if not done:
                if self._ticks > MAX_STEP_TICKS:
                    self.error = f"step '{step.label}' did not settle within {MAX_STEP_TICKS} ticks"
                    return Status.FAILURE
                return Status.RUNNING
            self.index += 1
            self._started = False
        return Status.SUCCESS

    def _stopped(self) -> bool:
        """Whether the tool has stood still (within :data:`BLOCKED_SHIFT` and :data:`BLOCKED_TURN`) for
        :data:`BLOCKED_TICKS` ticks."""
        self._tool_poses.append(np.array(self.robot.tool_pose(), dtype=float))
        if len(self._tool_poses) <= BLOCKED_TICKS:
            return False
        first, *rest = self._tool_poses
        for pose in rest:
            if float(np.linalg.norm(pose[:3, 3] - first[:3, 3])) >= BLOCKED_SHIFT:
                return False
            cosine = (float(np.trace(first[:3, :3].T @ pose[:3, :3])) - 1.0) / 2.0
            if math.acos(min(1.0, max(-1.0, cosine))) >= BLOCKED_TURN:
                return False
        return True

    def _start(self, step: Step) -> bool:
        if isinstance(step, ToolMove):
            pose = top_down_pose(step.position, step.yaw)
            if step.linear and step.joint_fallback:
                moving = move_straight_or_joint(self.robot, pose)
            else:
                moving = self.robot.command_tool_pose(pose, linear=step.linear)
            if not moving:
                x, y, z = step.position
                self.error = f"step '{step.label}': no IK solution for the tool at ({x:.2f}, {y:.2f}, {z:.2f})"
                return False
        elif isinstance(step, GripperMove):
            self.robot.command_gripper(step.opening)
        return True

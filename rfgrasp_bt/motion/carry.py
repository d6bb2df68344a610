"""Carrying a held item: level, at a height that clears every occluder, round the robot's base axis.

Moves are straight Cartesian lines (vertical near objects, level at :data:`CARRY_HEIGHT` when
carrying, in segments round the base axis where the direct line would pass over it:
:func:`carry_waypoints`); joint-space moves only where a line has no IK solution all along.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..config import WORKSPACE
from ..interfaces import Place, Robot
from .gripper import GRIPPER_OPEN
from .links import ARM_CLEARANCE, link_clearances
from .poses import tool_yaw, top_down_pose
from .script import GripperMove, Pause, Step, ToolMove

__all__ = [
    "CARRY_HEIGHT",
    "MIN_CARRY_RADIUS",
    "ARC_STEP",
    "LIFT_STEP",
    "lift_steps",
    "look_down_steps",
    "carry_waypoints",
    "release_steps",
    "carry_steps",
    "lowering_steps",
    "release_height_clear_of",
    "release_clearances",
    "walls_distance",
]

#: Tool height (m above the table top) for carrying items between places: clears every occluder.
CARRY_HEIGHT = 0.38
#: Carries keep the tool this far (m, horizontally) from the robot's base axis.
MIN_CARRY_RADIUS = 0.30
#: Largest bearing change (rad) of one straight segment of a carry around the base.
ARC_STEP = 0.35


#: Heights tried below the carry height (m) when the arm cannot reach straight up that far.
LIFT_STEP = 0.05


def lift_steps(robot: Robot, label: str = "lift", joint_fallback: bool = False) -> list[Step]:
    """Straight up from where the tool is to the carry height, or as high as the arm reaches there.

    Close to the robot's base axis a top-down tool at carry height has no IK solution: the lift then
    stops at the highest reachable height in :data:`LIFT_STEP` steps (none above the tool: no lift
    step at all), and the next move starts from there. With ``joint_fallback`` (nothing in the jaws), a
    lift whose straight line has no IK solution on the way (the top does) is a joint move instead.
    """
    pose = robot.tool_pose()
    x, y, z = (float(v) for v in pose[:3, 3])
    yaw = tool_yaw(pose)
    height = max(z, CARRY_HEIGHT)
    while robot.solve_ik(top_down_pose((x, y, height), yaw)) is None:
        height -= LIFT_STEP
        if height <= z:
            return []
    return [ToolMove((x, y, height), yaw, linear=True, label=label, joint_fallback=joint_fallback)]


def look_down_steps(robot: Robot, xy: np.ndarray, height: float) -> list[Step]:
    """Up from where the tool is (:func:`lift_steps`), then to a top-down pose ``height`` (m) over ``xy``: the
    wrist camera's view straight down on a spot, before a grasp there is chosen (the jaws are empty: a lift
    without a straight line is a joint move, as the move to the view is; stress soft_cover seed 200)."""
    return [*lift_steps(robot, joint_fallback=True), ToolMove((float(xy[0]), float(xy[1]), height), label="look down")]


def carry_waypoints(
    start_xy: np.ndarray, goal_xy: np.ndarray, base_xy: np.ndarray, min_radius: float = MIN_CARRY_RADIUS
) -> list[np.ndarray]:
    """Level waypoints (x, y) from ``start_xy`` to ``goal_xy`` that keep ``min_radius`` from the robot's base.

    The straight line when it stays clear; otherwise an arc about the base axis (bearing and radius
    interpolated, the radius never under ``min_radius``), in segments of at most ``ARC_STEP`` rad, the
    shorter way round. Near the base axis a top-down tool has no IK solution, and a joint-space
    detour there swings the arm fast enough to fling a held item.
    """
    start, goal, base = (np.asarray(v, dtype=float)[:2] for v in (start_xy, goal_xy, base_xy))
    span = goal - start
    t = float(np.clip(np.dot(base - start, span) / max(float(np.dot(span, span)), 1e-12), 0.0, 1.0))
    if float(np.linalg.norm(start + t * span - base)) >= min_radius:
        return [goal]
    r0, r1 = float(np.linalg.norm(start - base)), float(np.linalg.norm(goal - base))
    a0 = math.atan2(start[1] - base[1], start[0] - base[0])
    sweep = math.remainder(math.atan2(goal[1] - base[1], goal[0] - base[0]) - a0, 2 * math.pi)
    count = max(1, math.ceil(abs(sweep) / ARC_STEP))
    waypoints = []
    for k in range(1, count):
        f = k / count
        radius, bearing = max(min_radius, (1 - f) * r0 + f * r1), a0 + f * sweep
        waypoints.append(base + radius * np.array([math.cos(bearing), math.sin(bearing)]))
    return [*waypoints, goal]


def release_steps(robot: Robot, spot: np.ndarray, release_height: float, settle_ticks: int) -> list[Step]:
    """Lift, carry to above ``spot`` at carry height, lower to ``release_height``, open, settle, retreat."""
    yaw = tool_yaw(robot.tool_pose())
    return [*carry_steps(robot, spot), *lowering_steps(spot, yaw, release_height, settle_ticks)]


def carry_steps(robot: Robot, spot: np.ndarray) -> list[Step]:
    """Lift, then carry level to above ``spot`` at carry height (:func:`carry_waypoints`), the tool's yaw kept."""
    yaw = tool_yaw(robot.tool_pose())
    route = carry_waypoints(
        robot.tool_pose()[:2, 3], np.asarray(spot, dtype=float)[:2], np.array(WORKSPACE.robot_base[:2])
    )
    return [
        *lift_steps(robot),
        # Straight, steady segments at carry height: a joint-space move would fling the item out.
        *(
            ToolMove((float(wx), float(wy), CARRY_HEIGHT), yaw, linear=True, label="carry", joint_fallback=True)
            for wx, wy in route
        ),
    ]


def lowering_steps(spot: np.ndarray, yaw: float, release_height: float, settle_ticks: int) -> list[Step]:
    """From above ``spot``: lower to ``release_height``, open, settle, retreat to carry height."""
    x, y = float(spot[0]), float(spot[1])
    return [
        # Lowering onto what is already there may stall: the jaws then open where the tool stopped. A short
        # way down with no straight line (stress soft_cover seed 185: a cover held at the set-aside place) is
        # a joint move, not a failure that leaves the item hanging in the jaws over the next look-down.
        ToolMove(
            (x, y, release_height), yaw, linear=True, label="lower", give_up_ticks=settle_ticks * 6, joint_fallback=True
        ),
        GripperMove(GRIPPER_OPEN, label="release"),
        Pause(settle_ticks, label="settle"),
        ToolMove((x, y, CARRY_HEIGHT), yaw, linear=True, label="retreat"),
    ]


#: A bin's walls (m) round its inner box: what the arm's links keep :data:`~.links.ARM_CLEARANCE` from.
BIN_WALL = 0.01
#: Steps (m) in which a release over a place is raised until the links clear its walls.
RELEASE_RAISE_STEP = 0.02


def walls_distance(place: Place) -> Callable[[np.ndarray], np.ndarray]:
    """Points (N, 3) -> their distance (m) to a place's box: its inner box grown by :data:`BIN_WALL`, from its floor
    to its rim (0 inside)."""
    low = np.asarray(place.center, dtype=float) - np.asarray(place.half_extents, dtype=float) - BIN_WALL
    high = np.asarray(place.center, dtype=float) + np.asarray(place.half_extents, dtype=float) + BIN_WALL
    low[2] = float(place.center[2]) - 2 * float(place.half_extents[2]) - BIN_WALL
    high[2] = float(place.center[2])
    return lambda points: np.linalg.norm(np.maximum(np.maximum(low - points, points - high), 0.0), axis=-1)


def release_clearances(
    robot: Robot, obstacle_distance: Callable[[np.ndarray], np.ndarray], prefixes: tuple[str, ...]
) -> Callable[[np.ndarray, float], np.ndarray | None]:
    """(a spot's xy, a tool height) -> how far (m) each collision sphere named with one of ``prefixes`` stands from
    what ``obstacle_distance`` measures, with the tool top-down there at the yaw it has now (IK from where the arm
    is); None where that pose has no IK. What a release is checked by, over a bin or a free spot."""
    clearances = link_clearances(obstacle_distance, prefixes)
    yaw = tool_yaw(robot.tool_pose())
    q = robot.joint_positions()

    def at(xy: np.ndarray, height: float) -> np.ndarray | None:
        solved = robot.solve_ik(top_down_pose((float(xy[0]), float(xy[1]), float(height)), yaw), seed=q)
        return None if solved is None else clearances(solved)

    return at


def release_height_clear_of(robot: Robot, spot: np.ndarray, height: float, place: Place) -> float:
    """The lowest tool height from ``height`` up to :data:`CARRY_HEIGHT` at which the upper arm and forearm, at the
    release pose over ``spot`` (IK from where the arm is: the carry and the lowering keep its branch), keep
    :data:`~.links.ARM_CLEARANCE` from the place's walls and floor; :data:`CARRY_HEIGHT` when none below does.

    On the folded branch that reaches a bin near the base the forearm runs below the tool, and lowered to the usual
    release height it met the bin's wall (stress sorting 682, 683, 690, 695: one contact each)."""
    clearances = release_clearances(robot, walls_distance(place), ("upper_arm", "forearm"))
    level = float(height)
    while level < CARRY_HEIGHT:
        at_level = clearances(spot, level)
        if at_level is None or bool(np.all(at_level >= ARM_CLEARANCE)):
            return level  # out of reach there: the lowering stops where it can, as before
        level += RELEASE_RAISE_STEP
    return CARRY_HEIGHT

"""A drag that pulls a cover off the box it leans on, found in one height map, when there is nothing to pinch.

A cover dropped beside a tall box may come to lean on it: its plates stand steep, their folds point sideways, and
no top-down pinch closes on it (stress soft_cover seeds 562-590: every cover grasp and every grasp on the target
refused). A hand pulls such a sheet away instead. The closed jaws come down behind one of the cover's folds, on
the near side of the target, and move level away from the box: the fingertips push the fold, the cover slides
off the box, down and away from the target, where it lies flatter and can be pinched (or the target is bare).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..kinematics import GRIPPER, GripperGeometry, tips_below_tool
from ..motion.poses import top_down_pose
from .clearance import TABLE_LEVEL, camera_clears, palm_clears

if TYPE_CHECKING:
    from ..perception.heightmap import HeightMaps

__all__ = ["CoverDrag", "find_cover_drag", "DRAG_LENGTH", "NO_DRAG"]

#: Drag directions tried over a full turn (a drag has a sense).
DRAG_YAWS = 16
#: How far (m) the fingertips move along the drag.
DRAG_LENGTH = 0.18
#: Where (m ahead of the target's estimate, along the drag) the fingertips may come down: clear of the target.
START_RANGE = (0.03, 0.14)
#: The fingertips come down this far (m) below the top under them: they rest on the cover, not above it.
PRESS_DEPTH = 0.004
#: What the fingertips push: something within HOOK_REACH (m) ahead that stands HOOK_RISE (m) above them.
HOOK_RISE = 0.01
HOOK_REACH = 0.05
#: Under the fingertips at the start: a cover (at least this high, m), not the bare table.
MIN_START_TOP = 0.015
#: What the cover leans on: behind the target (within ANCHOR_REACH, m) something ANCHOR_RISE (m) above the start.
ANCHOR_REACH = 0.12
ANCHOR_RISE = 0.05
#: Half the closed fingers' width (m) either side of the drag line: what the profile reads across it. Along the
#: drag the start's top is read on the line alone: the fingers' block, coming down on a slope, pushes the light
#: cover under its uphill edge down and aside (a stalled descent ends the skill: ``drag_cover``).
FINGER_HALF_WIDTH = GRIPPER.finger_size[1] / 2
#: Along the drag, the palm's and the camera's clearance is checked every this much (m).
PATH_STEP = 0.02
#: Why no drag was found: the check the start that got furthest failed, in the order they are made.
NO_DRAG = (
    f"nothing stands {100 * ANCHOR_RISE:.0f} cm higher behind the target for the cover to lean on, or nothing covers "
    "the near side",
    "no fold on the cover's near side stands up for the closed jaws to push",
    "no frame saw the way the fingertips would take",
    "the way does not end over bare table",
    "the palm or the wrist camera would meet the map on the way",
    "the arm does not reach the drag's ends with its links clear of the map",
)
_NO_FOLD, _UNSEEN, _NO_TABLE, _PALM_OR_CAMERA, _OUT_OF_REACH = range(1, len(NO_DRAG))


@dataclass(frozen=True)
class CoverDrag:
    """The tool points where the closed fingertips come down and where the drag ends, and the tool yaw."""

    start: np.ndarray  # (3,) tool point at the start of the drag (the fingertips PRESS_DEPTH into the cover)
    end: np.ndarray  # (3,) tool point at its end, as high
    yaw: float  # tool yaw: the closing axis along the drag or across it, whichever palm and camera clear the map
    anchor: float  # height (m) of the highest thing behind the target along the drag's line


def _profile(
    heightmaps: HeightMaps, origin: np.ndarray, direction: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """At each distance ``t`` along ``direction`` from ``origin``: the highest seen cell across the closed fingers'
    width (-inf where no frame saw any), and whether a frame saw all of them."""
    across = np.array([-direction[1], direction[0]])
    w = np.arange(-FINGER_HALF_WIDTH, FINGER_HALF_WIDTH + 1e-9, heightmaps.resolution)
    points = origin + t[:, None, None] * direction + w[None, :, None] * across
    cells = heightmaps.world_to_pixel(points.reshape(-1, 2))
    inside = heightmaps.contains(cells)
    cells = np.where(inside[:, None], cells, 0)
    seen = inside & heightmaps.observed[cells[:, 0], cells[:, 1]]
    heights = np.where(seen, heightmaps.height[cells[:, 0], cells[:, 1]], -np.inf)
    return heights.reshape(len(t), len(w)).max(axis=1), seen.reshape(len(t), len(w)).all(axis=1)


def find_cover_drag(
    heightmaps: HeightMaps,
    target_xy: np.ndarray,
    reaches: Callable[[np.ndarray], bool] | None = None,
    length: float = DRAG_LENGTH,
    gripper: GripperGeometry = GRIPPER,
) -> CoverDrag | str:
    """The drag that best pulls what covers ``target_xy`` off the tallest thing behind it; where there is none, why
    (of :data:`NO_DRAG`: the check that the start which got furthest failed).

    Along each of :data:`DRAG_YAWS` directions: something at least :data:`ANCHOR_RISE` higher than the start
    stands behind the target (what the cover leans on); the fingertips come down on the cover between
    :data:`START_RANGE` ahead of the target, with a fold or a step ahead of them to push (:data:`HOOK_RISE`
    within :data:`HOOK_REACH`); a frame saw their whole way, which ends over the table; the palm and the wrist
    camera clear the map all along it (what is pushed lies below the palm), and the arm ``reaches`` both ends
    (IK, links clear of the map). Of those, the one with the tallest thing behind, then the start nearest the
    target.
    """
    res = heightmaps.resolution
    target = np.asarray(target_xy, dtype=float)[:2]
    tip_below_tool = tips_below_tool(gripper)
    t = np.arange(-ANCHOR_REACH, START_RANGE[1] + length + res, res)
    best: tuple[tuple[float, float], CoverDrag] | None = None
    furthest = 0  # index into NO_DRAG of the furthest check a start failed
    for k in range(DRAG_YAWS):
        yaw = 2 * math.pi * k / DRAG_YAWS
        direction = np.array([math.cos(yaw), math.sin(yaw)])
        profile, seen = _profile(heightmaps, target, direction, t)
        anchor = float(profile[t < 0].max())
        for i in (int(v) for v in np.flatnonzero((t >= START_RANGE[0]) & (t <= START_RANGE[1]))):
            top = float(profile[i])
            tips = top - PRESS_DEPTH
            if top < MIN_START_TOP or anchor < top + ANCHOR_RISE:
                continue
            failed = _way_fails(profile, seen, t, i, tips, length, res)
            if failed:
                furthest = max(furthest, failed)
                continue
            if best is not None and (anchor, -t[i]) <= best[0]:
                break  # a later start along this line scores no better
            start = target + t[i] * direction
            drag = _feasible_drag(heightmaps, start, direction, tips + tip_below_tool, length, reaches, gripper)
            if isinstance(drag, int):
                furthest = max(furthest, drag)
                continue
            best = ((anchor, -float(t[i])), CoverDrag(drag[0], drag[1], drag[2], anchor))
            break
    return NO_DRAG[furthest] if best is None else best[1]


def _way_fails(
    profile: np.ndarray, seen: np.ndarray, t: np.ndarray, i: int, tips: float, length: float, res: float
) -> int:
    """0 when a start at ``t[i]`` (fingertips at ``tips``) has a fold ahead to push, a seen way and an end over the
    table; otherwise the index into :data:`NO_DRAG` of the first of those it lacks."""
    ahead = (t > t[i]) & (t <= t[i] + HOOK_REACH)
    if not (profile[ahead] >= tips + HOOK_RISE).any():
        return _NO_FOLD
    end_t = t[i] + length
    if not seen[(t >= t[i]) & (t <= end_t + 2 * res)].all():
        return _UNSEEN
    if float(profile[np.abs(t - end_t) <= 2 * res].max()) > max(tips, TABLE_LEVEL):
        return _NO_TABLE  # the drag would push the cover into something
    return 0


def _feasible_drag(
    heightmaps: HeightMaps,
    start_xy: np.ndarray,
    direction: np.ndarray,
    tool_z: float,
    length: float,
    reaches: Callable[[np.ndarray], bool] | None,
    gripper: GripperGeometry,
) -> tuple[np.ndarray, np.ndarray, float] | int:
    """Start and end tool points and a yaw at which the palm and the wrist camera clear the map along the whole
    drag and the arm reaches its two ends; where no yaw does, the index into :data:`NO_DRAG` of why. The closing
    axis lies along the drag first (the palm's narrow side leads), then across it (the palm reaches less far back,
    over the cover behind the start), each at both half turns (the camera on either side)."""
    steps = np.arange(0.0, length + 1e-9, PATH_STEP)
    points = [np.array([*(start_xy + s * direction), tool_z]) for s in steps]
    heading = math.atan2(direction[1], direction[0])
    why = _PALM_OR_CAMERA
    for quarter in (0.0, math.pi / 2):
        if not all(palm_clears(heightmaps, point, heading + quarter, gripper) for point in points):
            continue
        for turn in (0.0, math.pi):
            yaw = heading + quarter + turn
            if not all(camera_clears(heightmaps, point, yaw) for point in points):
                continue
            if reaches is not None and not all(reaches(top_down_pose(point, yaw)) for point in (points[0], points[-1])):
                why = _OUT_OF_REACH
                continue
            return points[0], points[-1], yaw
    return why

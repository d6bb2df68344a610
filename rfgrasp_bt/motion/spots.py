"""Where a carried item goes down: spread along a named place, or a free table spot near the work."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..config import WORKSPACE
from ..interfaces import Place, Robot
from ..skill import SkillContext
from .carry import release_clearances
from .links import ALL_SPHERES, ARM_CLEARANCE

if TYPE_CHECKING:  # scipy is imported when a map is built, not when the motion layer loads
    from ..perception.heightmap import HeightMaps

__all__ = [
    "NEARBY_CLEARANCE",
    "NEARBY_HALF_SIDE",
    "spread_spot",
    "free_spot_near",
    "release_clear",
    "set_aside_spot",
    "choose_set_aside_spot",
]

#: Where successive items go in a place, as fractions of its half extents: spread out, not stacked.
_SPREAD = ((0.0, 0.0), (0.45, 0.45), (-0.45, -0.45), (0.45, -0.45), (-0.45, 0.45), (0.0, 0.5), (0.0, -0.5))

#: A free spot must be this far (m) from the target, and flat table over a square of twice this half side.
NEARBY_CLEARANCE = 0.16
NEARBY_HALF_SIDE = 0.06


def spread_spot(place: Place, count: int) -> np.ndarray:
    """Where the ``count``-th item put in ``place`` goes (0 first): spread over it, not stacked."""
    dx, dy = _SPREAD[count % len(_SPREAD)]
    return place.center + np.array([dx * place.half_extents[0], dy * place.half_extents[1], 0.0])


def free_spot_near(
    maps: HeightMaps,
    target: np.ndarray,
    places: dict[str, Place],
    tool_xy: np.ndarray,
    arm_clear: Callable[[np.ndarray], bool] | None = None,
) -> np.ndarray | None:
    """The free table spot closest to the tool on rings around the target: seen, flat, no place, in reach, and
    where given, ``arm_clear`` (the spot's xy -> whether the arm may release there).

    Putting a wrong item down near the work instead of in a distant set-aside area saves travel (each
    cover or pile item would otherwise cost a round trip); the spot keeps ``NEARBY_CLEARANCE`` from the
    target and must have been seen empty (height below 1 cm over the whole square).
    """
    half = int(round(NEARBY_HALF_SIDE / maps.resolution))
    base = np.array(WORKSPACE.robot_base[:2])
    free: list[tuple[float, np.ndarray]] = []
    for radius in (NEARBY_CLEARANCE, NEARBY_CLEARANCE + 0.06, NEARBY_CLEARANCE + 0.12):
        for angle in np.linspace(0.0, 2 * math.pi, 24, endpoint=False):
            xy = np.asarray(target)[:2] + radius * np.array([math.cos(angle), math.sin(angle)])
            inside = WORKSPACE.x_range[0] + 0.08 <= xy[0] <= WORKSPACE.x_range[1] - 0.08 and (
                WORKSPACE.y_range[0] + 0.08 <= xy[1] <= WORKSPACE.y_range[1] - 0.08
            )
            if not inside or not 0.25 <= float(np.linalg.norm(xy - base)) <= 0.70:
                continue
            if any(np.all(np.abs(xy - p.center[:2]) <= p.half_extents[:2] + 0.06) for p in places.values()):
                continue
            r, c = maps.world_to_pixel(xy)
            rows, cols = slice(max(r - half, 0), r + half + 1), slice(max(c - half, 0), c + half + 1)
            patch_seen = maps.observed[rows, cols]
            if patch_seen.size < (2 * half + 1) ** 2 or not patch_seen.all():
                continue
            if float(maps.height[rows, cols].max()) > 0.01:
                continue
            free.append((float(np.linalg.norm(xy - tool_xy)), np.array([xy[0], xy[1], 0.0])))
    for _, spot in sorted(free, key=lambda candidate: candidate[0]):
        if arm_clear is None or arm_clear(spot[:2]):
            return spot
    return None


def release_clear(
    robot: Robot, obstacle_distance: Callable[[np.ndarray], np.ndarray], height: float
) -> Callable[[np.ndarray], bool]:
    """A spot's xy -> whether the whole arm (camera, palm and links) keeps :data:`~.links.ARM_CLEARANCE` from the
    map with the tool ``height`` over it (:func:`~.carry.release_clearances`).

    A flat, empty patch of table can lie right beside a tall box: lowered to release, the wrist camera, which
    stands out to the side of the tool, met the box's face (stress multi_pile 682; the map showed it 1 cm from the
    camera's sphere)."""
    clearances = release_clearances(robot, obstacle_distance, ALL_SPHERES)

    def clear(xy: np.ndarray) -> bool:
        at_release = clearances(xy, height)
        return at_release is not None and bool(np.all(at_release >= ARM_CLEARANCE))

    return clear


def set_aside_spot(places: dict[str, Place], name: str, away_from: np.ndarray | None, count: int) -> np.ndarray:
    """Where to put an item down: the named place (items spread along it), else a table margin far from the task.

    The fallback picks, of four spots on the table's left and right margins, the one farthest from
    ``away_from`` (the target's estimate), so a set-aside item never lands back on the target region.
    """
    if name in places:
        return spread_spot(places[name], count)
    margin_y = WORKSPACE.y_range[1] - 0.08
    candidates = np.array(
        [[0.05, margin_y, 0.0], [0.05, -margin_y, 0.0], [0.25, margin_y, 0.0], [0.25, -margin_y, 0.0]]
    )
    if away_from is None:
        return candidates[count % len(candidates)]
    distance = np.linalg.norm(candidates[:, :2] - np.asarray(away_from)[:2], axis=1)
    return candidates[int(np.argmax(distance))]


def choose_set_aside_spot(
    ctx: SkillContext, place: str, target: np.ndarray | None, count: int, release_height: float
) -> np.ndarray:
    """Where a wrongly grasped item goes: ``nearby`` (a free spot near the target, seen in a fresh frame
    fused into the run's workspace map, where the arm clears the map when it releases the item ``release_height``
    over it), else the named place; the set-aside area when nothing is free.

    ``count``: how many items were set aside before this one (they spread out).
    """
    places = ctx.world.places()
    if place == "nearby" and target is not None:
        from ..perception.workspace_map import WorkspaceMap

        workspace_map = ctx.resource("workspace_map", WorkspaceMap)
        workspace_map.integrate(ctx.capture())
        arm_clear = release_clear(ctx.robot, workspace_map.obstacle_distance, release_height)
        spot = free_spot_near(workspace_map.heightmaps(), target, places, ctx.robot.tool_pose()[:2, 3], arm_clear)
        if spot is not None:
            return spot
        place = "set_aside"
    return set_aside_spot(places, place, target, count)

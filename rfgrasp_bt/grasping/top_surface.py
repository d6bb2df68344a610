"""A top-down pinch on the highest thing near a point that the jaws can close around, found in one depth frame.

Whatever lies on top of a target region (a cover, an item of a pile) is what must come off first;
``remove_cover`` grasps it with :func:`find_top_surface_grasp`. "Highest" alone is not enough: a cover
draped against a tall box leaves the box's flat top as the highest surface near the target, and jaws
closed on a flat top hold nothing. A parallel jaw holds what stands up between its fingers: a fold of
the cover, an item's edge. So a grasp is only a grasp where both open fingers come down beside what
they close on, with room below the closing line (:func:`pinch_clear`), what they close on fits between
them as a whole (not the corner of a box's flat top), and the palm and the wrist camera stay clear of the
map.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..config import WORKSPACE, Workspace
from ..interfaces import CameraFrame
from ..kinematics import GRIPPER, GripperGeometry
from .clearance import camera_clears, closes_on_item, palm_clears, top_patch_extent

if TYPE_CHECKING:  # scipy (under the height maps) is imported when a cover grasp is planned, not at load
    from ..perception.heightmap import HeightMaps

__all__ = ["TopSurfaceGrasp", "find_top_surface_grasp", "local_heightmaps", "pinch_clear"]

#: Jaw yaws tried over a half turn (a half turn more is the same pinch).
PINCH_YAWS = 16
#: What the fingers come down on must lie this much (m) below the closing line (``grip_depth`` under the top).
PINCH_MARGIN = 0.003
#: A pinch must hold with the grasp point this far (m) off along the closing axis: depth noise and the
#: controller's few millimetres.
PINCH_TOLERANCE = 0.003
#: Anything lower than this (m above the table) is the table, not something to take off.
MIN_TOP = 0.012
#: Score of a spot: its top height less this times its distance from the target (m per m). Higher first
#: (what lies on top comes off first), but a spot 10 cm farther must stand 3 cm higher to be preferred.
DISTANCE_WEIGHT = 0.3
#: How far (m) beyond the search radius the map reaches, for the palm (5.5 cm to its end) and the wrist camera.
CLEARANCE_MARGIN = 0.15
#: Candidates checked for palm and camera clearance, best score first, before giving up.
MAX_CHECKED = 300


@dataclass(frozen=True)
class TopSurfaceGrasp:
    """A top-down pinch near a point: where (the top of what is pinched), the jaw yaw, and how many
    pinchable spots the frame showed within the search radius."""

    position: np.ndarray  # (3,) top of what the jaws close on
    yaw: float
    opening: float  # jaw opening on the way down: the narrowest that spans what is pinched and fits beside it
    candidates: int
    heightmaps: HeightMaps  # the frame's map it was found in (for the grasp's clearance)


def local_heightmaps(frame: CameraFrame, center: np.ndarray, half_size: float, resolution: float = 0.002) -> HeightMaps:
    """A height map of one frame over the square ``half_size`` (m) about ``center``'s xy."""
    from ..perception.heightmap import HeightMapFusion

    cx, cy = float(center[0]), float(center[1])
    box = Workspace(
        x_range=(cx - half_size, cx + half_size),
        y_range=(cy - half_size, cy + half_size),
        z_range=(WORKSPACE.z_range[0], WORKSPACE.z_range[0] + 0.6),
    )
    fusion = HeightMapFusion(box, resolution=resolution, fill_radius=2)
    fusion.integrate(frame)
    return fusion.maps()


def _cropped(heightmaps: HeightMaps, center: np.ndarray, half_size: float) -> HeightMaps:
    """The part of a map within ``half_size`` (m) of ``center``'s xy."""
    from ..perception.heightmap import HeightMaps

    low = np.maximum(heightmaps.world_to_pixel(np.asarray(center)[:2] - half_size), 0)
    high = np.minimum(heightmaps.world_to_pixel(np.asarray(center)[:2] + half_size) + 1, heightmaps.shape)
    window = (slice(int(low[0]), int(high[0])), slice(int(low[1]), int(high[1])))
    return HeightMaps(
        color=heightmaps.color[window],
        height=heightmaps.height[window],
        observed=heightmaps.observed[window],
        origin=heightmaps.origin + low * heightmaps.resolution,
        resolution=heightmaps.resolution,
    )


def _finger_footprint(yaw: float, gripper: GripperGeometry, resolution: float) -> np.ndarray:
    """Cells under one finger (thickness along the closing axis, width across, one cell more each way)."""
    half_along = gripper.finger_size[0] / 2 + resolution
    half_across = gripper.finger_size[1] / 2 + resolution
    n = int(math.ceil(math.hypot(half_along, half_across) / resolution))
    offsets = np.arange(-n, n + 1) * resolution
    dx, dy = np.meshgrid(offsets, offsets, indexing="ij")  # rows follow x, columns y (HeightMaps)
    along = dx * math.cos(yaw) + dy * math.sin(yaw)
    across = -dx * math.sin(yaw) + dy * math.cos(yaw)
    return (np.abs(along) <= half_along) & (np.abs(across) <= half_across)


def _shifted(values: np.ndarray, rows: int, cols: int, fill: float | bool) -> np.ndarray:
    """``values`` read ``(rows, cols)`` cells away: out[r, c] = values[r + rows, c + cols], ``fill`` off the map."""
    out = np.full_like(values, fill)
    h, w = values.shape
    src = values[max(rows, 0) : h + min(rows, 0), max(cols, 0) : w + min(cols, 0)]
    out[max(-rows, 0) : h + min(-rows, 0), max(-cols, 0) : w + min(-cols, 0)] = src
    return out


def pinch_clear(
    heightmaps: HeightMaps,
    yaw: float,
    openings: Sequence[float],
    grip_depth: float,
    gripper: GripperGeometry = GRIPPER,
) -> np.ndarray:
    """Per opening and cell (len(openings), H, W): whether jaws opened that wide, closing along ``yaw``, can
    pinch what stands at the cell.

    Both fingers' footprints, beside the cell along the closing axis, must lie at least ``grip_depth`` +
    :data:`PINCH_MARGIN` below the cell's top (cells no frame saw count as in the way), and must stay so with the
    grasp point :data:`PINCH_TOLERANCE` off either way along that axis. A flat top fails (the fingers would land
    on it), and so does the edge of a tall box (one finger lands on the box). ``grip_depth`` is the tool point's
    depth: the fingertips reach 1 cm lower, which this check does not count (README, *What is simplified*).
    """
    from scipy import ndimage

    res = heightmaps.resolution
    under = np.where(heightmaps.observed, heightmaps.height, np.inf).astype(np.float64)
    finger = ndimage.maximum_filter(under, footprint=_finger_footprint(yaw, gripper, res), mode="constant", cval=np.inf)
    step = np.array([math.cos(yaw), math.sin(yaw)]) / res
    slack_rows, slack_cols = (int(v) for v in np.round(PINCH_TOLERANCE * step))
    lowest_top = heightmaps.height - grip_depth - PINCH_MARGIN
    out = np.empty((len(openings), *heightmaps.shape), dtype=bool)
    for i, opening in enumerate(openings):
        rows, cols = (int(v) for v in np.round((opening / 2 + gripper.finger_size[0] / 2) * step))
        beside = np.maximum(_shifted(finger, rows, cols, np.inf), _shifted(finger, -rows, -cols, np.inf))
        clear = heightmaps.observed & (beside <= lowest_top)
        out[i] = (
            clear & _shifted(clear, slack_rows, slack_cols, False) & _shifted(clear, -slack_rows, -slack_cols, False)
        )
    return out


def find_top_surface_grasp(
    frame: CameraFrame,
    center: np.ndarray,
    radius: float,
    avoid: Sequence[np.ndarray] = (),
    avoid_radius: float = 0.03,
    openings: Sequence[float] = (0.03, 0.045, 0.06, 0.08),
    grip_depth: float = 0.012,
    gripper: GripperGeometry = GRIPPER,
    reaches: Callable[[np.ndarray, float], bool] | None = None,
) -> TopSurfaceGrasp | None:
    """The best pinch within ``radius`` (xy) of ``center`` in a depth frame: the highest, nearest spot the
    jaws (opened to one of ``openings``, closing ``grip_depth`` below its top) can close around, with the palm
    and the wrist camera clear, and no wall's top edge; None when there is none. At a spot the jaws close across the
    narrowest direction of what they pinch (its top patch), opened to the narrowest opening that spans it and fits:
    the folds of a cover lie a few centimetres apart, and wider jaws land on the next fold.

    A divider's bare top is a 2 cm ridge the jaws span as they would a fold, and the highest spot near the target: it
    is left out where :func:`~rfgrasp_bt.grasping.clearance.closes_on_item` calls it a wall's edge (what stands round
    it lies far lower), as for a grasp (stress soft_cover seeds 496, 527, 544: three pinches each on a divider's top,
    a contact each, nothing held). A cover draped over a divider hangs high round its ridge and stays a pinch.

    Spots within ``avoid_radius`` (xy) of an ``avoid`` point (grasps that held nothing) are left out, so that a
    retry aims elsewhere. ``reaches(grasp_point, yaw)``: whether the arm takes the pinch with its links clear of
    the workspace map (a cover draped over a tall divider: reaching in low to its ridge, the forearm lies on it).
    """
    around = local_heightmaps(frame, center, radius + CLEARANCE_MARGIN)  # for the palm and the camera
    maps = _cropped(around, center, radius + max(openings) / 2 + gripper.finger_size[0] + PINCH_TOLERANCE)
    xy = maps.pixel_to_world(np.stack(np.indices(maps.shape), axis=-1).astype(np.float64))
    distance = np.linalg.norm(xy - np.asarray(center, dtype=float)[:2], axis=-1)
    allowed = (distance <= radius) & maps.observed & (maps.height >= MIN_TOP + grip_depth)
    for missed in avoid:
        allowed &= np.linalg.norm(xy - np.asarray(missed, dtype=float)[:2], axis=-1) > avoid_radius
    if not allowed.any():
        return None
    yaws = [k * math.pi / PINCH_YAWS for k in range(PINCH_YAWS)]
    fits = np.stack([pinch_clear(maps, yaw, openings, grip_depth, gripper) for yaw in yaws], axis=1)  # (o, yaw, H, W)
    pinchable = allowed & fits.any(axis=(0, 1))
    score = np.where(pinchable, maps.height - DISTANCE_WEIGHT * distance, -np.inf)
    candidates = int(pinchable.sum())
    patch_extent = top_patch_extent(maps)
    widths = np.asarray(openings, dtype=float)
    for flat in np.argsort(score, axis=None)[::-1][: min(candidates, MAX_CHECKED)]:
        r, c = (int(v) for v in np.unravel_index(flat, score.shape))
        position = np.array([*xy[r, c], float(maps.height[r, c]) + WORKSPACE.z_range[0]])
        if not closes_on_item(around, position):
            continue
        grasp_point = position - np.array([0.0, 0.0, grip_depth])
        # Across the narrowest direction of what is pinched; the narrowest opening that fits it and its place.
        extents = {k: patch_extent(r, c, yaws[k]) for k in range(PINCH_YAWS) if fits[:, k, r, c].any()}
        for k in sorted(extents, key=extents.__getitem__):
            fitting = widths[fits[:, k, r, c] & (widths >= extents[k])]
            if not len(fitting):
                continue
            for yaw in (yaws[k], yaws[k] + math.pi):
                if (
                    palm_clears(around, grasp_point, yaw, gripper)
                    and camera_clears(around, grasp_point, yaw)
                    and (reaches is None or reaches(grasp_point, yaw))
                ):
                    return TopSurfaceGrasp(position, yaw, float(fitting.min()), candidates, around)
    return None

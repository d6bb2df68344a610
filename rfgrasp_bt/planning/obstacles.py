"""Obstacles for the planner: vertical boxes (yawed about z) fitted to the map's occupied voxels.

Boxes keep the collision and occlusion constraints few and smooth (a handful per scene instead of
thousands of voxels). Each box is the smallest-footprint rectangle around its cluster, so a wall
standing at an angle does not swell into an axis-aligned box that swallows the space behind it.
Objects rest on the table, so each box reaches down to the table top; the unseen back of an object
is not added (that space is an occluded region, which the planner explores).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from ..config import WORKSPACE, Workspace

__all__ = ["ObstacleBox", "fit_boxes", "pedestal_box", "boxes_matrix", "BOX_ROWS"]


@dataclass(frozen=True)
class ObstacleBox:
    center: np.ndarray  # (3,) world frame
    half_extents: np.ndarray  # (3,) along the box's own axes
    yaw: float = 0.0  # rotation of the box's x axis about world z (rad)

    def local(self, points: np.ndarray) -> np.ndarray:
        """World points ((3,) or (N, 3)) in the box's frame."""
        d = np.asarray(points, dtype=float) - self.center
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], d[..., 2]], axis=-1)

    def distance(self, point: np.ndarray) -> float:
        """Signed distance lower bound (L-infinity; negative inside), the planner's collision measure."""
        return float(self.distances(np.asarray(point, dtype=float)[None])[0])

    def distances(self, points: np.ndarray) -> np.ndarray:
        """:meth:`distance` of each row of ``points`` (N, 3), at once."""
        local = self.local(np.asarray(points, dtype=float).reshape(-1, 3))
        return np.max(np.abs(local) - self.half_extents, axis=1)


def pedestal_box(workspace: Workspace = WORKSPACE) -> ObstacleBox:
    """The robot's own pedestal, which the wrist camera rarely maps (it stands behind the arm)."""
    x, y, height = workspace.robot_base
    r = workspace.pedestal_radius
    return ObstacleBox(center=np.array([x, y, height / 2]), half_extents=np.array([r, r, height / 2]))


def fit_boxes(
    points: np.ndarray,
    voxel_size: float = 0.01,
    table_height: float = 0.0,
    min_voxels: int = 5,
    floor_clearance: float = 0.015,
    merge_gap: int = 2,
) -> list[ObstacleBox]:
    """One box per cluster of occupied points above the table (points: (N, 3), world).

    Surfaces seen at grazing angles come out of a TSDF in fragments, so voxels less than ``merge_gap``
    voxels apart belong to one cluster. Points within ``floor_clearance`` of the table top are the table
    itself and are dropped; clusters of fewer than ``min_voxels`` voxels are noise.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    points = points[points[:, 2] > table_height + floor_clearance]
    if len(points) == 0:
        return []
    origin = points.min(axis=0) - merge_gap * voxel_size
    idx = np.floor((points - origin) / voxel_size).astype(int)
    grid = np.zeros(idx.max(axis=0) + 1 + merge_gap, dtype=bool)
    grid[tuple(idx.T)] = True
    joined = ndimage.binary_dilation(grid, np.ones((3, 3, 3), dtype=bool), iterations=merge_gap) if merge_gap else grid
    labels, count = ndimage.label(joined, structure=np.ones((3, 3, 3), dtype=bool))
    point_labels = labels[tuple(idx.T)]
    boxes = []
    for label in range(1, count + 1):
        members = np.unique(idx[point_labels == label], axis=0)
        if len(members) < min_voxels:
            continue
        boxes.extend(_split_boxes(origin + (members + 0.5) * voxel_size, voxel_size, table_height, min_voxels))
    return boxes


def _split_boxes(
    centres: np.ndarray, voxel_size: float, table_height: float, min_voxels: int, depth: int = 3
) -> list[ObstacleBox]:
    """One box for a compact cluster; a sparse one (say two walls meeting at an angle) is split in two.

    Sparse: less than ``_MIN_FILL`` of the box's footprint is covered by the cluster. The split cuts the
    box's long axis at the median (or, where that leaves a side empty, at the middle), recursively
    (``depth`` levels at most).
    """
    box = _oriented_box(centres, voxel_size, table_height)
    cells = np.unique(np.floor(centres[:, :2] / voxel_size).astype(int), axis=0)
    footprint = 4.0 * box.half_extents[0] * box.half_extents[1] / voxel_size**2
    if depth == 0 or len(cells) >= _MIN_FILL * footprint or len(centres) < 2 * min_voxels:
        return [box]
    along = box.local(centres)[:, 0]
    # A wall seen edge-on stacks many voxels at one position along the axis, which can then be the
    # median itself: cut at the middle of the extent instead, and keep the one box if neither cut
    # leaves two real clusters.
    for threshold in (np.median(along), 0.5 * (along.min() + along.max())):
        cut = along < threshold
        if min(int(cut.sum()), int((~cut).sum())) >= min_voxels:
            break
    else:
        return [box]
    return [
        *_split_boxes(centres[cut], voxel_size, table_height, min_voxels, depth - 1),
        *_split_boxes(centres[~cut], voxel_size, table_height, min_voxels, depth - 1),
    ]


def _footprint_yaw(xy: np.ndarray) -> float:
    """Yaw of the smallest-area rectangle around the points (N, 2), its x axis along the longer side.

    The smallest rectangle has a side on the convex hull (rotating calipers), so the hull's edge
    directions are the only candidates. Unlike the principal axis, it stays square to a box seen from
    one side and above, whose voxels form an L.
    """
    if len(xy) < 3:
        return 0.0
    try:
        hull = xy[ConvexHull(xy).vertices]
    except QhullError:  # collinear: the line's own direction
        span = xy[np.argmax(np.linalg.norm(xy - xy[0], axis=1))] - xy[0]
        return float(np.arctan2(span[1], span[0]))
    edges = np.roll(hull, -1, axis=0) - hull
    best_yaw, best_area = 0.0, np.inf
    for yaw in np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2)):
        c, s = np.cos(yaw), np.sin(yaw)
        extent = np.ptp(hull @ np.array([[c, -s], [s, c]]), axis=0)
        if extent[0] * extent[1] < best_area - 1e-12:
            best_area = extent[0] * extent[1]
            best_yaw = float(yaw if extent[0] >= extent[1] else yaw + np.pi / 2)
    return best_yaw


def _oriented_box(centres: np.ndarray, voxel_size: float, table_height: float) -> ObstacleBox:
    """The smallest-footprint box around voxel centres (see :func:`_footprint_yaw`), from the table up."""
    yaw = _footprint_yaw(centres[:, :2] - centres[:, :2].mean(axis=0))
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.column_stack([c * centres[:, 0] + s * centres[:, 1], -s * centres[:, 0] + c * centres[:, 1]])
    low = np.array([*(local.min(axis=0) - voxel_size / 2), table_height])
    high = np.array([*(local.max(axis=0) + voxel_size / 2), centres[:, 2].max() + voxel_size / 2])
    mid = (low + high) / 2.0
    center = np.array([c * mid[0] - s * mid[1], s * mid[0] + c * mid[1], mid[2]])
    return ObstacleBox(center=center, half_extents=(high - low) / 2.0, yaw=yaw)


#: A cluster covering less of its box's footprint than this is split (see ``_split_boxes``).
_MIN_FILL = 0.35

#: Rows of a box column in :func:`boxes_matrix`: centre (3), half extents (3), cos and sin of the yaw.
BOX_ROWS = 8


def boxes_matrix(boxes: list[ObstacleBox], count: int) -> np.ndarray:
    """8 x count matrix (centre; half extents; cos, sin yaw), padded with tiny boxes far below the table."""
    M = np.zeros((BOX_ROWS, count))
    M[:3, :] = np.array([0.0, 0.0, -10.0])[:, None]
    M[3:6, :] = 0.01
    M[6, :] = 1.0
    for b, box in enumerate(boxes[:count]):
        M[:3, b] = box.center
        M[3:6, b] = box.half_extents
        M[6:, b] = np.cos(box.yaw), np.sin(box.yaw)
    return M

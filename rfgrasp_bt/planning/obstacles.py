"""Obstacles for the planner: axis-aligned boxes fitted to the map's occupied voxels.

Boxes keep the collision and occlusion constraints few and smooth (a handful per scene instead of
thousands of voxels). Objects rest on the table, so each box reaches down to the table top; the
unseen back of an object is not added (that space is an occluded region, which the planner explores).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = ["ObstacleBox", "fit_boxes", "boxes_matrix"]


@dataclass(frozen=True)
class ObstacleBox:
    center: np.ndarray  # (3,) world frame
    half_extents: np.ndarray  # (3,)

    def distance(self, point: np.ndarray) -> float:
        """Signed distance lower bound (L-infinity; negative inside), the planner's collision measure."""
        return float(np.max(np.abs(np.asarray(point) - self.center) - self.half_extents))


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
        low = origin + members.min(axis=0) * voxel_size
        high = origin + (members.max(axis=0) + 1) * voxel_size
        low[2] = table_height
        boxes.append(ObstacleBox(center=(low + high) / 2.0, half_extents=(high - low) / 2.0))
    return boxes


def boxes_matrix(boxes: list[ObstacleBox], count: int) -> np.ndarray:
    """6 x count matrix (centre; half extents), padded with tiny boxes far below the table."""
    M = np.zeros((6, count))
    M[:3, :] = np.array([0.0, 0.0, -10.0])[:, None]
    M[3:, :] = 0.01
    for b, box in enumerate(boxes[:count]):
        M[:3, b] = box.center
        M[3:, b] = box.half_extents
    return M

"""A top-down grasp on the highest surface near a point, found in one depth frame's point cloud.

Whatever lies on top of a target region (a cover, an item of a pile) is what must come off first;
``remove_cover`` grasps it with :func:`find_top_surface_grasp`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..interfaces import CameraFrame

__all__ = ["TopSurfaceGrasp", "find_top_surface_grasp"]


@dataclass(frozen=True)
class TopSurfaceGrasp:
    """A top-down grasp on the highest surface near a point: where, how high, and the jaw yaw."""

    position: np.ndarray  # (3,) top of the surface
    yaw: float
    points: int


def _world_points(frame: CameraFrame) -> np.ndarray:
    from ..perception.heightmap import world_image

    points, valid = world_image(frame)
    return points[valid].astype(np.float64)


def _highest_patch(points: np.ndarray, top_z: float) -> np.ndarray:
    """One connected surface of the top points: two ridges side by side are two grasps, not one between them.

    Of the patches (points linked within 1 cm in xy) that reach the top height, the largest.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(points[:, :2]).query_pairs(r=0.01, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points)))
    _, labels = connected_components(graph, directed=False)
    best, best_size = -1, 0
    for label in np.unique(labels):
        members = labels == label
        if points[members, 2].max() >= top_z - 0.005 and members.sum() > best_size:
            best, best_size = int(label), int(members.sum())
    return points[labels == best]


def find_top_surface_grasp(
    frame: CameraFrame,
    center: np.ndarray,
    radius: float,
    avoid: Sequence[np.ndarray] = (),
    avoid_radius: float = 0.03,
) -> TopSurfaceGrasp | None:
    """The highest surface within ``radius`` (xy) of ``center`` seen in a depth frame, and a jaw yaw across it.

    Whatever lies on top of the target region (a cover, an item of the pile) is what must come off
    first. The jaws close across the short side of that top surface (its principal axes in xy).
    Points within ``avoid_radius`` (xy) of an ``avoid`` point (grasps that held nothing) are left out,
    so that a retry aims elsewhere.
    """
    points = _world_points(frame)
    near = np.linalg.norm(points[:, :2] - np.asarray(center)[:2], axis=1) <= radius
    for missed in avoid:
        near &= np.linalg.norm(points[:, :2] - np.asarray(missed)[:2], axis=1) > avoid_radius
    points = points[near & (points[:, 2] > 0.008)]
    if len(points) < 10:
        return None
    top_z = float(np.percentile(points[:, 2], 98))
    top = points[points[:, 2] >= top_z - 0.012]
    top = _highest_patch(top, top_z)
    xy = top[:, :2] - top[:, :2].mean(axis=0)
    if len(top) >= 3:
        _, vectors = np.linalg.eigh(np.cov(xy.T))
        minor = vectors[:, 0]
    else:
        minor = np.array([1.0, 0.0])
    # The jaws close along the tool's x axis (the sim's gripper, like the 2F-85): point it across the short side.
    yaw = math.atan2(float(minor[1]), float(minor[0]))
    yaw = (yaw + math.pi / 2) % math.pi - math.pi / 2
    position = np.array([*top[:, :2].mean(axis=0), top_z])
    return TopSurfaceGrasp(position=position, yaw=yaw, points=len(top))

"""A map's ``obstacle_distance`` made of one solid cube of voxel centres: link-clearance tests without a TSDF."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree


def voxel_cube(centre: np.ndarray, half: float = 0.03, step: float = 0.01) -> Callable[[np.ndarray], np.ndarray]:
    """The map's obstacle distance with one solid cube of voxel centres round ``centre``."""
    axis = np.arange(-half, half + 1e-9, step)
    points = np.asarray(centre) + np.stack(np.meshgrid(axis, axis, axis), axis=-1).reshape(-1, 3)
    tree = cKDTree(points)
    return lambda query: tree.query(np.atleast_2d(query))[0]

"""Occluded regions as 3D Gaussians, and frontier voxels (Sec. IV-A; Kahn et al. 2015).

An occluded region is a 6-connected component of occluded voxels (unknown voxels that lay inside
some camera frustum behind an observed surface, see ``tsdf``). Each is summarised by the mean and
covariance of its voxel centres; the covariance adds each voxel's own spread (``voxel_size**2 / 12``
per axis) so that a one-voxel region is not a point. Re-extracting after every frame is the belief
update: voxels the camera has now seen leave the region, so its covariance trace falls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = ["OccludedRegion", "extract_regions", "frontier_mask"]

_SIX_CONNECTED = ndimage.generate_binary_structure(3, 1)


@dataclass(frozen=True)
class OccludedRegion:
    """One occluded region of the workspace summarised as a Gaussian (world frame, metres)."""

    mean: np.ndarray  # (3,)
    covariance: np.ndarray  # (3, 3) m^2
    voxel_count: int
    #: Whether this is the region containing (or nearest to) the tag: the paper's m = 1.
    is_target: bool = False
    #: Distance from the tag to the region's nearest voxel centre (0 inside; nan without a tag).
    distance_to_tag: float = float("nan")

    @property
    def trace(self) -> float:
        return float(np.trace(self.covariance))


def extract_regions(
    occluded: np.ndarray,
    origin: np.ndarray,
    voxel_size: float,
    min_voxels: int = 27,
    tag_position: np.ndarray | None = None,
) -> list[OccludedRegion]:
    """Connected components of ``occluded`` with at least ``min_voxels`` voxels, as Gaussians.

    Largest first; with a tag, the region containing it (or with the nearest voxel) is flagged.
    """
    labels, count = ndimage.label(occluded, structure=_SIX_CONNECTED)
    if count == 0:
        return []
    sizes = np.bincount(labels.reshape(-1), minlength=count + 1)
    keep = np.flatnonzero(sizes >= max(int(min_voxels), 1))
    keep = keep[keep > 0]
    remap = np.zeros(count + 1, dtype=labels.dtype)
    remap[keep] = np.arange(1, len(keep) + 1, dtype=labels.dtype)
    labels = remap[labels]
    if len(keep) == 0:
        return []

    index = np.argwhere(labels > 0)
    which = labels[labels > 0] - 1
    points = origin + (index + 0.5) * voxel_size
    n = np.bincount(which, minlength=len(keep)).astype(np.float64)
    sums = np.stack([np.bincount(which, weights=points[:, i], minlength=len(keep)) for i in range(3)], axis=1)
    means = sums / n[:, None]
    centred = points - means[which]
    second = np.empty((len(keep), 3, 3))
    for i in range(3):
        for j in range(i, 3):
            s = np.bincount(which, weights=centred[:, i] * centred[:, j], minlength=len(keep)) / n
            second[:, i, j] = second[:, j, i] = s
    second += np.eye(3) * voxel_size**2 / 12.0

    distances = np.full(len(keep), np.nan)
    target = -1
    if tag_position is not None:
        tag = np.asarray(tag_position, dtype=np.float64).reshape(3)
        d = np.linalg.norm(points - tag, axis=1)
        distances = ndimage.minimum(d, labels=which + 1, index=np.arange(1, len(keep) + 1))
        distances = np.asarray(distances, dtype=np.float64)
        # Within half a voxel diagonal of a region voxel centre counts as inside the region.
        distances[distances <= 0.5 * np.sqrt(3) * voxel_size] = 0.0
        target = int(np.argmin(distances))

    regions = [
        OccludedRegion(
            mean=means[k],
            covariance=second[k],
            voxel_count=int(n[k]),
            is_target=k == target,
            distance_to_tag=float(distances[k]),
        )
        for k in range(len(keep))
    ]
    regions.sort(key=lambda r: -r.voxel_count)
    return regions


def frontier_mask(unknown: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Unknown voxels with a free 6-neighbour: where looking next reveals new space."""
    near_free = ndimage.binary_dilation(free, structure=_SIX_CONNECTED)
    return unknown & near_free

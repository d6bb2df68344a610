"""From height maps and an attention source to the network's input, and from a chosen pixel back to the world.

RF attention (Sec. V-B): crop the maps to ``crop_size`` around the tag's estimate, and an RF kernel: a
2D Gaussian at the tag whose std is the estimate's (x, y) std, floored at ``min_kernel_std`` so an
over-confident estimate cannot shrink the attention below the reader's real resolution.
Colour attention (the baseline, Yang et al. 2020): crop around the centroid of the largest green blob
in the colour height map; the kernel is that crop's green mask, dilated a few cells so the jaw centre
may sit on the blob's edge. No green blob in view means the baseline has nothing to attend to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..config import GraspingConfig
from ..interfaces import TagEstimate
from ..kinematics import GRIPPER, GripperGeometry
from ..perception.color import green_mask
from ..perception.heightmap import HeightMaps, rf_crop, rf_kernel
from .replay import GraspObservation

#: The paper's grasping parameters (a frozen dataclass, safe as a shared default).
PAPER_GRASPING = GraspingConfig()

__all__ = ["AttentionCrop", "rf_attention", "color_attention", "pixel_to_grasp", "finger_floor", "rotation_to_yaw"]


@dataclass(frozen=True)
class AttentionCrop:
    """A network input plus the cropped maps it came from (for pixel -> world) and the attention centre."""

    observation: GraspObservation
    crop: HeightMaps
    center_xy: np.ndarray


def rf_attention(
    heightmaps: HeightMaps, tag: TagEstimate, config: GraspingConfig = PAPER_GRASPING, min_kernel_std: float = 0.01
) -> AttentionCrop:
    center = np.asarray(tag.position, dtype=float)[:2]
    crop = rf_crop(heightmaps, center, config.crop_size)
    std = np.maximum(tag.std[:2], min_kernel_std) / crop.resolution
    pixel = crop.world_to_pixel(center)
    kernel = rf_kernel(crop.shape, pixel, std)
    return AttentionCrop(GraspObservation(crop.color.copy(), crop.height.copy(), kernel), crop, center)


def color_attention(
    heightmaps: HeightMaps, config: GraspingConfig = PAPER_GRASPING, dilation: int = 3, min_cells: int = 10
) -> AttentionCrop | None:
    """Colour attention, or None when no green blob of at least ``min_cells`` cells is in the maps."""
    mask = green_mask(heightmaps.color) & heightmaps.observed & (heightmaps.height > 0.003)
    labels, count = ndimage.label(mask)
    if count == 0:
        return None
    sizes = ndimage.sum(mask, labels, index=np.arange(1, count + 1))
    largest = int(np.argmax(sizes)) + 1
    if sizes[largest - 1] < min_cells:
        return None
    rows, cols = np.nonzero(labels == largest)
    center = heightmaps.pixel_to_world(np.array([rows.mean(), cols.mean()]))
    crop = rf_crop(heightmaps, center, config.crop_size)
    crop_mask = green_mask(crop.color) & crop.observed & (crop.height > 0.003)
    kernel = ndimage.binary_dilation(crop_mask, iterations=dilation).astype(np.float32)
    return AttentionCrop(GraspObservation(crop.color.copy(), crop.height.copy(), kernel), crop, center)


def rotation_to_yaw(angle: float) -> float:
    """World yaw of the jaw-closing direction for a rotation angle (rows run along x, columns along y)."""
    d_col, d_row = math.cos(angle), math.sin(angle)
    return math.atan2(d_col, d_row)


def pixel_to_grasp(
    crop: HeightMaps,
    row: int,
    col: int,
    grasp_depth: float = 0.02,
    min_height: float = 0.015,
    window: int = 2,
    yaw: float | None = None,
    gripper: GripperGeometry = GRIPPER,
    mapped_floor_margin: float = 0.006,
) -> np.ndarray:
    """World grasp point for a crop cell: ``grasp_depth`` below the local top, never below ``min_height``
    over the floor the fingers come down on.

    The local top is the highest cell within ``window`` cells, so a grasp aimed at an object's edge
    still closes around it instead of driving the fingertips into its top face. The floor is the table
    (0), or, given the jaws' ``yaw``, :func:`finger_floor`: an item on the floor of an open box is
    grasped ``min_height`` over that floor, not over the table beneath it. The fingertips reach 1 cm below
    the tool point, so ``min_height`` leaves them 5 mm above the table: a finger that comes down on the edge of
    the item tilts the gripper a few degrees, and with 2 mm the other finger struck the table (stress soft_cover
    684, 735: the tool 11-14 mm up, a fingertip on the table); a floor read from the map lies up to a
    few millimetres above the lowest cell under a finger (stress multi_pile seed 524: a 1 cm box floor read at
    6 mm, both fingertips on it), so such a floor adds ``mapped_floor_margin``.
    """
    xy = crop.pixel_to_world(np.array([row, col], dtype=float))
    r0, r1 = max(row - window, 0), min(row + window + 1, crop.shape[0])
    c0, c1 = max(col - window, 0), min(col + window + 1, crop.shape[1])
    top = float(crop.height[r0:r1, c0:c1].max())
    floor = 0.0 if yaw is None else finger_floor(crop, xy, yaw, gripper)
    lowest = min_height if floor <= 0.0 else floor + min_height + mapped_floor_margin
    return np.array([xy[0], xy[1], max(top - grasp_depth, lowest)])


def finger_floor(crop: HeightMaps, xy: np.ndarray, yaw: float, gripper: GripperGeometry = GRIPPER) -> float:
    """Where the open fingers' tips come down (m): the lowest observed cell under each finger's footprint,
    the lower of the two; 0 (the table) for a finger over cells the crop has not observed."""
    closing = np.array([math.cos(yaw), math.sin(yaw)])
    across = np.array([-closing[1], closing[0]])
    offset = gripper.stroke / 2 + gripper.finger_size[0] / 2
    along = np.linspace(-gripper.finger_size[0] / 2, gripper.finger_size[0] / 2, 3)
    width = np.linspace(-gripper.finger_size[1] / 2, gripper.finger_size[1] / 2, 7)
    floors = []
    for side in (1.0, -1.0):
        finger = np.asarray(xy, dtype=float)[:2] + side * offset * closing
        points = finger + along[:, None, None] * closing + width[None, :, None] * across
        cells = crop.world_to_pixel(points.reshape(-1, 2))
        cells = cells[crop.contains(cells)]
        seen = cells[crop.observed[cells[:, 0], cells[:, 1]]] if len(cells) else cells
        floors.append(float(crop.height[seen[:, 0], seen[:, 1]].min()) if len(seen) else 0.0)
    return max(0.0, min(floors))

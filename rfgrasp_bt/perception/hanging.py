"""Whether something hangs from the jaws, as the wrist camera sees it after a lift.

The jaw opening tells a held item from empty jaws, but not a soft cover pinched by a thin fold: the fingers
close to within a millimetre and the grasp reads as "nothing held" while the cover comes up with them (stress
soft_cover seed 334: two of three such pinches lifted the cover 10-15 cm; the next look down took the cover
hanging from the jaws for the highest thing to pinch). What hangs below the fingertips stands well above
the map there, in the camera's view beside the jaws; what the map shows below does not.
"""

from __future__ import annotations

import numpy as np

from ..interfaces import CameraFrame
from .heightmap import HeightMaps, world_image

__all__ = ["HANG_RADIUS", "HANG_DEPTH", "ABOVE_MAP", "MIN_HANGING_PIXELS", "hanging_pixels", "something_hangs"]

#: How far (m) from the tool's axis, and how far below the tool point, a hanging item is looked for.
HANG_RADIUS = 0.08
HANG_DEPTH = 0.30
#: A point this much (m) above the map's height at its cell is not part of what the map shows.
ABOVE_MAP = 0.03
#: Pixels of such points that make "something hangs from the jaws" (a 320 x 240 frame of a pinched cover: 6,500).
MIN_HANGING_PIXELS = 200


def hanging_pixels(frame: CameraFrame, tool_position: np.ndarray, heightmaps: HeightMaps) -> int:
    """Pixels of ``frame`` (the arm masked out) that lie under the tool, within :data:`HANG_RADIUS` of its axis
    and :data:`HANG_DEPTH` below it, and :data:`ABOVE_MAP` above ``heightmaps`` where they are.

    Pass the cautious height map (:meth:`WorkspaceMap.cautious_heightmaps`): a wall whose top no frame saw
    stands as high as it may, so its side in view is not taken for something hanging.
    """
    tool = np.asarray(tool_position, dtype=float)
    points, valid = world_image(frame)
    points = points[valid].astype(np.float64)
    offset = points[:, :2] - tool[:2]
    near = np.einsum("ij,ij->i", offset, offset) <= HANG_RADIUS**2
    below = (points[:, 2] < tool[2]) & (points[:, 2] > tool[2] - HANG_DEPTH)
    candidates = points[near & below]
    cells = heightmaps.world_to_pixel(candidates[:, :2])
    inside = heightmaps.contains(cells)
    ground = np.zeros(len(candidates))
    ground[inside] = heightmaps.height[cells[inside, 0], cells[inside, 1]]
    return int(np.count_nonzero(candidates[:, 2] > ground + ABOVE_MAP))


def something_hangs(frame: CameraFrame, tool_position: np.ndarray, heightmaps: HeightMaps) -> bool:
    """Whether at least :data:`MIN_HANGING_PIXELS` pixels show something hanging from the jaws."""
    return hanging_pixels(frame, tool_position, heightmaps) >= MIN_HANGING_PIXELS

"""What a grasp's 11 cm crop cannot show: whether the palm and the way in clear the fused map."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..kinematics import GRIPPER, UR5E, GripperGeometry

if TYPE_CHECKING:  # scipy is imported when a map is built, not when this module loads
    from ..perception.heightmap import HeightMaps

__all__ = ["TRANSIT_CLEARANCE", "TRANSIT_HALF_WIDTH", "PALM_CLEARANCE", "palm_clears"]

#: The tool moves across to a grasp this high (m) over what the map shows within
#: ``TRANSIT_HALF_WIDTH`` of its way (the open jaws and the wrist camera beside them).
TRANSIT_CLEARANCE = 0.06
TRANSIT_HALF_WIDTH = 0.08

#: The palm must stay this far (m) above what the map shows under it at the grasp.
PALM_CLEARANCE = 0.01


def palm_clears(heightmaps: HeightMaps, position: np.ndarray, yaw: float, gripper: GripperGeometry = GRIPPER) -> bool:
    """Whether the palm, over a top-down grasp at ``position`` with the jaws closing along ``yaw``, clears the map.

    The palm (11 cm along the closing axis) reaches past the 11 cm RF crop the network decides on, so
    a grasp beside a tall box can look good to the network and still drive the palm into the box.
    """
    bottom = float(position[2]) + float(UR5E.flange_to_tool[2, 3]) - gripper.palm_size[2]
    along = np.array([math.cos(yaw), math.sin(yaw)]) * (gripper.palm_size[0] / 2 + PALM_CLEARANCE)
    center = np.asarray(position, dtype=float)[:2]
    top = heightmaps.highest_along(center - along, center + along, gripper.palm_size[1] / 2 + PALM_CLEARANCE)
    return top < bottom - PALM_CLEARANCE

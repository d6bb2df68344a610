"""What a grasp must clear beyond the network's crop: the palm, the open fingers, the way across.

The network decides on an 11 cm crop around the attention centre; the gripper is larger than what it
sees there (the palm spans 11 cm along the closing axis, the open fingers stand 4.75 cm either side of
the grasp point) and the tool crosses the table to get there. These checks read the fused height map,
so the skill at run time and the training environment judge a grasp the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..interfaces import Robot
from ..kinematics import GRIPPER, UR5E, ArmModel, GripperGeometry
from ..motion.grasp import wrist_points
from ..motion.poses import top_down_pose

if TYPE_CHECKING:  # scipy is imported when a map is built, not when this module loads
    from ..perception.heightmap import HeightMaps
    from .policy import GraspDecision

__all__ = [
    "TRANSIT_CLEARANCE",
    "TRANSIT_HALF_WIDTH",
    "PALM_CLEARANCE",
    "FINGER_TOLERANCE",
    "palm_clears",
    "camera_clears",
    "fingers_clear",
    "transit_height",
    "feasibility",
]

#: The tool moves across to a grasp this high (m) over what the map shows within
#: ``TRANSIT_HALF_WIDTH`` of its way (the open jaws and the wrist camera beside them).
TRANSIT_CLEARANCE = 0.06
TRANSIT_HALF_WIDTH = 0.08
#: The palm must stay this far (m) above what the map shows under it at the grasp.
PALM_CLEARANCE = 0.01
#: The wrist camera's housing, as a sphere (m) about its optical centre (the planner's camera sphere).
CAMERA_RADIUS = 0.03
#: An open finger may come down on something at most this much (m) higher than the top it grasps:
#: loose clutter that the finger pushes aside, not a box wall or a divider.
FINGER_TOLERANCE = 0.01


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


def fingers_clear(heightmaps: HeightMaps, position: np.ndarray, yaw: float, gripper: GripperGeometry = GRIPPER) -> bool:
    """Whether both open fingers come down beside what the grasp closes on, not onto something taller.

    A grasp on an item against a box wall or a divider closes across it: one finger lands on the wall
    (the palm, higher up, may still clear a low box). The top the grasp closes on is the highest cell
    within 1 cm of ``position``; each finger's footprint (its thickness along the closing axis, its
    width across, plus a map cell) may rise at most :data:`FINGER_TOLERANCE` above it.
    """
    center = np.asarray(position, dtype=float)[:2]
    cell = heightmaps.resolution
    grasped_top = heightmaps.highest_along(center, center, 0.01)
    closing = np.array([math.cos(yaw), math.sin(yaw)])
    offset = gripper.stroke / 2 + gripper.finger_size[0] / 2
    half_thickness = gripper.finger_size[0] / 2 + cell
    for side in (1.0, -1.0):
        finger = center + side * offset * closing
        top = heightmaps.highest_along(
            finger - half_thickness * closing, finger + half_thickness * closing, gripper.finger_size[1] / 2 + cell
        )
        if top > grasped_top + FINGER_TOLERANCE:
            return False
    return True


def transit_height(heightmaps: HeightMaps, tool_xy: np.ndarray, position: np.ndarray) -> float:
    """World z the tool keeps crossing from ``tool_xy`` to above ``position``: clear of the map on the way.

    Given :meth:`WorkspaceMap.cautious_heightmaps`, also clear of what may stand there unseen (a wall
    whose top no frame saw).
    """
    return heightmaps.highest_along(tool_xy, position, TRANSIT_HALF_WIDTH) + TRANSIT_CLEARANCE


def camera_clears(heightmaps: HeightMaps, position: np.ndarray, yaw: float, arm: ArmModel = UR5E) -> bool:
    """Whether the wrist camera and its mount, beside the gripper of a top-down grasp at ``position``, ``yaw``,
    stay above what the map shows under them: the camera comes down with the gripper, and beside a tall
    box it strikes the box before the fingers reach the grasp."""
    for point in wrist_points(position, yaw, arm):
        top = heightmaps.highest_along(point[:2], point[:2], CAMERA_RADIUS)
        if float(point[2]) - CAMERA_RADIUS < top + PALM_CLEARANCE:
            return False
    return True


def feasibility(heightmaps: HeightMaps, robot: Robot) -> Callable[[GraspDecision], bool]:
    """The check :meth:`GraspPolicy.decide` applies to its candidates: palm and fingers clear, and at one of
    the two half turns the wrist camera clears the map and the arm reaches (IK).

    Pass :meth:`WorkspaceMap.cautious_heightmaps` where there is a map: what a frame never saw counts.
    """

    def feasible(decision: GraspDecision) -> bool:
        if not palm_clears(heightmaps, decision.position, decision.yaw):
            return False
        if not fingers_clear(heightmaps, decision.position, decision.yaw):
            return False
        return any(
            camera_clears(heightmaps, decision.position, decision.yaw + turn)
            and robot.solve_ik(top_down_pose(decision.position, decision.yaw + turn)) is not None
            for turn in (0.0, math.pi)
        )

    return feasible

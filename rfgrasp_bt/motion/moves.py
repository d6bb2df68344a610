""" "Straight line, else joint move": the one way every motion falls back from a Cartesian line."""

from __future__ import annotations

import numpy as np

from ..interfaces import Robot
from .poses import joint_step

__all__ = ["move_straight_or_joint", "short_joint_move"]


def move_straight_or_joint(robot: Robot, pose: np.ndarray, max_joint_step: float | None = None) -> bool:
    """Command a straight Cartesian line to ``pose``; where the line has no IK solution all along, a joint move.

    Without ``max_joint_step`` the joint move is the robot's own (``command_tool_pose(linear=False)``).
    With it, the joint target is solved from the current joints and refused when any joint would turn
    more than that (rad): a short move that keeps the arm on its IK branch, e.g. a grasp's descent.
    False when neither move is possible.
    """
    if robot.command_tool_pose(pose, linear=True):
        return True
    if max_joint_step is None:
        return robot.command_tool_pose(pose, linear=False)
    return short_joint_move(robot, pose, max_joint_step)


def short_joint_move(robot: Robot, pose: np.ndarray, max_joint_step: float) -> bool:
    """Command a joint move to ``pose`` solved from the current joints; False (nothing commanded) where there is no
    solution or a joint would turn more than ``max_joint_step`` (rad): the move stays on the arm's IK branch."""
    q = robot.solve_ik(pose)
    if q is None or joint_step(q, robot.joint_positions()) > max_joint_step:
        return False
    robot.command_joints(q)
    return True

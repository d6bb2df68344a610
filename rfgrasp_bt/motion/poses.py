"""Top-down tool poses and the small pose arithmetic every motion shares."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["top_down_pose", "tool_yaw", "yaw_near", "joint_step"]


def top_down_pose(position: ArrayLike, yaw: float) -> np.ndarray:
    """Tool pose pointing straight down (tool z = world -z) with the tool x axis at ``yaw`` in the table plane.

    The jaws close along the tool's x axis, so ``yaw`` is the world direction of the closing motion.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    pose = np.eye(4)
    pose[:3, :3] = [[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]]
    pose[:3, 3] = position
    return pose


def tool_yaw(tool_pose: np.ndarray) -> float:
    """The world direction (rad) of the tool's x axis in the table plane: the jaws' closing direction."""
    return math.atan2(float(tool_pose[1, 0]), float(tool_pose[0, 0]))


def yaw_near(yaw: float, current_tool_pose: np.ndarray) -> float:
    """The jaw yaw equivalent to ``yaw`` (a half turn is the same grasp) closest to the tool's current one."""
    current = math.atan2(current_tool_pose[1, 0], current_tool_pose[0, 0])
    candidates = [yaw + k * math.pi for k in (-2, -1, 0, 1, 2)]
    return min(candidates, key=lambda a: abs(math.atan2(math.sin(a - current), math.cos(a - current))))


def joint_step(q_a: np.ndarray, q_b: np.ndarray) -> float:
    """The largest single-joint rotation (rad) between two configurations."""
    return float(np.max(np.abs(np.asarray(q_a) - np.asarray(q_b))))

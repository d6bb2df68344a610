"""The initial trajectory: a straight Cartesian line of the camera toward a viewpoint, through IK.

The paper seeds the optimiser with a straight line from the end-effector to the RFID location
(Sec. IV-B(a)). Driving the camera *onto* the tag would put it inside the clutter and too close to
focus, so the line ends at a viewpoint ``standoff`` metres from the tag, above it and leaning back
toward the robot, with the camera looking at the tag. The unbiased explorer uses the same line toward
the centroid of the occluded regions instead (no RF information).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..config import WORKSPACE
from ..kinematics import UR5E, ArmModel, camera_pose
from .ik import solve_pose_ik

__all__ = ["look_at_viewpoint", "straight_line_seed", "limit_steps"]


def look_at_viewpoint(
    target: np.ndarray,
    current_camera: np.ndarray,
    standoff: float = 0.30,
    lean: float = 0.35,
    base: np.ndarray | None = None,
) -> np.ndarray:
    """Camera pose ``standoff`` m from ``target`` (above it, leaning toward the robot) looking at it.

    The roll about the viewing axis is the one closest to the current camera's, so the seed does not
    spin the wrist.
    """
    base = WORKSPACE.base_pose() if base is None else base
    target = np.asarray(target, dtype=float)
    toward_robot = base[:3, 3] - target
    toward_robot[2] = 0.0
    norm = np.linalg.norm(toward_robot)
    toward_robot = toward_robot / norm if norm > 1e-9 else np.zeros(3)
    direction = np.array([0.0, 0.0, 1.0]) + lean * toward_robot
    direction /= np.linalg.norm(direction)
    position = target + standoff * direction
    z = -direction
    x = current_camera[:3, 0] - np.dot(current_camera[:3, 0], z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(current_camera[:3, 1], z)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = position
    return pose


def limit_steps(path: np.ndarray, horizon: int, step_limit: float) -> np.ndarray:
    """(horizon + 1, n) waypoints along a dense joint path, at most ``step_limit`` rad apart per joint.

    The trajectory follows the path as far as the step limit allows in ``horizon`` steps, then holds.
    """
    out = [path[0]]
    current = path[0].copy()
    i = 1
    while len(out) < horizon + 1:
        # Advance along the path to the farthest dense point within the step limit.
        while i < len(path) and np.max(np.abs(path[i] - current)) <= step_limit:
            i += 1
        if i >= len(path):
            current = path[-1].copy()
        elif np.max(np.abs(path[i - 1] - current)) > 1e-12:
            current = path[i - 1].copy()
        else:  # one dense step exceeds the limit: move toward it by the limit
            current = current + np.clip(path[i] - current, -step_limit, step_limit)
        out.append(current.copy())
    return np.array(out)


def straight_line_seed(
    q0: np.ndarray,
    goal: np.ndarray,
    horizon: int,
    step_limit: float,
    base: np.ndarray | None = None,
    arm: ArmModel = UR5E,
    resolution: float = 0.02,
) -> np.ndarray:
    """(horizon + 1, n) joints moving the camera on a straight line (slerped orientation) toward ``goal``."""
    base = WORKSPACE.base_pose() if base is None else base
    start = camera_pose(q0, base, arm)
    length = np.linalg.norm(goal[:3, 3] - start[:3, 3])
    angle = np.linalg.norm(Rotation.from_matrix(goal[:3, :3] @ start[:3, :3].T).as_rotvec())
    n = max(2, int(np.ceil(max(length / resolution, angle / (resolution * 5)))) + 1)
    fractions = np.linspace(0.0, 1.0, n)[1:]
    rotations = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([start[:3, :3], goal[:3, :3]])))(fractions).as_matrix()
    path = [np.asarray(q0, dtype=float)]
    q = path[0]
    travel = 0.0  # the step-limited trajectory cannot get past this much Chebyshev path length
    for s, rotation in zip(fractions, rotations, strict=True):
        if travel > horizon * step_limit:
            break
        pose = np.eye(4)
        pose[:3, :3] = rotation
        pose[:3, 3] = (1 - s) * start[:3, 3] + s * goal[:3, 3]
        q, _ = solve_pose_ik(pose, q, mount=arm.flange_to_camera, base=base, arm=arm, iterations=30)
        travel += float(np.max(np.abs(q - path[-1])))
        path.append(q)
    return limit_steps(np.array(path), horizon, step_limit)

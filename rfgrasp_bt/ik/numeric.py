"""Damped-least-squares inverse kinematics on the DH forward kinematics: a best effort, never None.

The planner's seed (:mod:`rfgrasp_bt.planning.seed`) turns Cartesian via points into joints with it.
Unlike the exact :func:`~.closed_form.solve_ik`, it always returns joints (within limits): for an
out-of-reach pose the nearest it gets, position first, which the seed needs to bend its line round
what the arm cannot reach.
"""

from __future__ import annotations

import numpy as np

from ..config import WORKSPACE
from ..kinematics import UR5E, ArmModel, link_frames

__all__ = ["frame_jacobian", "solve_pose_ik", "rotation_error"]


def rotation_error(R_current: np.ndarray, R_target: np.ndarray) -> np.ndarray:
    """World-frame rotation vector taking ``R_current`` to ``R_target`` (axis * angle)."""
    R = R_target @ R_current.T
    cos = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-9:
        return 0.5 * axis
    if np.pi - angle < 1e-6:  # 180 deg: the antisymmetric part vanishes; take the axis from R + I
        w, v = np.linalg.eigh((R + np.eye(3)) / 2.0)
        return angle * v[:, np.argmax(w)]
    return angle * axis / (2.0 * np.sin(angle))


def frame_jacobian(q: np.ndarray, mount: np.ndarray, base: np.ndarray, arm: ArmModel = UR5E) -> tuple:
    """Pose of ``flange @ mount`` and its geometric Jacobian (6 x n: linear rows, then angular)."""
    frames = link_frames(q, base, arm)
    pose = frames[-1] @ mount
    p = pose[:3, 3]
    J = np.zeros((6, arm.dof))
    for i in range(arm.dof):
        z = frames[i][:3, 2]
        r = p - frames[i][:3, 3]
        J[:3, i] = (z[1] * r[2] - z[2] * r[1], z[2] * r[0] - z[0] * r[2], z[0] * r[1] - z[1] * r[0])  # z x r
        J[3:, i] = z
    return pose, J


def solve_pose_ik(
    target: np.ndarray,
    q_seed: np.ndarray,
    mount: np.ndarray | None = None,
    base: np.ndarray | None = None,
    arm: ArmModel = UR5E,
    iterations: int = 100,
    damping: float = 0.05,
    orientation_weight: float = 0.3,
    tolerance: float = 1e-4,
) -> tuple[np.ndarray, float]:
    """Joints putting ``flange @ mount`` at ``target`` starting from ``q_seed``; returns (q, residual).

    Orientation errors are weighted down (radians count ``orientation_weight`` metres) so that, when
    the target is out of reach, the position is matched first. Joints stay inside the arm's limits.
    """
    mount = arm.flange_to_camera if mount is None else mount
    base = WORKSPACE.base_pose() if base is None else base
    q = np.asarray(q_seed, dtype=float).copy()
    W = np.diag([1.0, 1.0, 1.0, orientation_weight, orientation_weight, orientation_weight])
    residual = np.inf
    for _ in range(iterations):
        pose, J = frame_jacobian(q, mount, base, arm)
        err = np.concatenate([target[:3, 3] - pose[:3, 3], rotation_error(pose[:3, :3], target[:3, :3])])
        werr = W @ err
        residual = float(np.linalg.norm(werr))
        if residual < tolerance:
            break
        Jw = W @ J
        dq = Jw.T @ np.linalg.solve(Jw @ Jw.T + damping**2 * np.eye(6), werr)
        step = np.linalg.norm(dq)
        if step > 0.3:
            dq *= 0.3 / step
        q = np.clip(q + dq, arm.lower_limits, arm.upper_limits)
    return q, residual

"""Closed-form inverse kinematics of the UR5e from the same DH table as the forward kinematics.

A UR arm has up to eight solutions for a flange pose (shoulder left/right, wrist up/down, elbow
up/down). Solving in closed form (Andersen, "Kinematics of a UR5", 2018) and then picking the
solution nearest the seed is exact, fast (tens of microseconds) and never falls into a local
minimum, which a numeric solver from a distant seed does. A few Gauss-Newton steps polish the
result against rounding near singularities.
"""

from __future__ import annotations

import math

import numpy as np

from ..kinematics import UR5E, ArmModel, dh_matrix, forward_kinematics, link_frames

__all__ = ["flange_ik_solutions", "solve_ik", "pose_error"]


def _inv(T: np.ndarray) -> np.ndarray:
    R, p = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ p
    return out


def flange_ik_solutions(T06: np.ndarray, arm: ArmModel = UR5E, wrist_singular_q6: float = 0.0) -> list[np.ndarray]:
    """All closed-form joint solutions (angles in (-pi, pi]) for a flange pose in the base frame."""
    j = arm.joints
    d1, a2, a3, d4, d6 = j[0].d, j[1].a, j[2].a, j[3].d, j[5].d
    del d1  # absorbed by T01 below
    p05 = T06 @ np.array([0.0, 0.0, -d6, 1.0])
    r05 = math.hypot(p05[0], p05[1])
    if r05 < abs(d4) + 1e-9:
        return []
    psi = math.atan2(p05[1], p05[0])
    phi = math.acos(np.clip(d4 / r05, -1.0, 1.0))
    T60 = _inv(T06)
    solutions: list[np.ndarray] = []
    for s1 in (1.0, -1.0):
        q1 = psi + s1 * phi + math.pi / 2
        c5 = (T06[0, 3] * math.sin(q1) - T06[1, 3] * math.cos(q1) - d4) / d6
        if abs(c5) > 1.0 + 1e-9:
            continue
        for s5 in (1.0, -1.0):
            q5 = s5 * math.acos(np.clip(c5, -1.0, 1.0))
            sin5 = math.sin(q5)
            if abs(sin5) < 1e-9:
                q6 = wrist_singular_q6
            else:
                q6 = math.atan2(
                    (-T60[1, 0] * math.sin(q1) + T60[1, 1] * math.cos(q1)) / sin5,
                    (T60[0, 0] * math.sin(q1) - T60[0, 1] * math.cos(q1)) / sin5,
                )
            T01 = dh_matrix(q1, j[0])
            T45 = dh_matrix(q5, j[4])
            T56 = dh_matrix(q6, j[5])
            T14 = _inv(T01) @ T06 @ _inv(T45 @ T56)
            # Joints 2-4 are parallel: a planar two-link arm in frame 1's x-y plane.
            px, py = T14[0, 3], T14[1, 3]
            r14 = math.hypot(px, py)
            c3 = (r14**2 - a2**2 - a3**2) / (2 * a2 * a3)
            if abs(c3) > 1.0 + 1e-9:
                continue
            for s3 in (1.0, -1.0):
                q3 = s3 * math.acos(np.clip(c3, -1.0, 1.0))
                q2 = math.atan2(py, px) - math.atan2(a3 * math.sin(q3), a2 + a3 * math.cos(q3))
                T12 = dh_matrix(q2, j[1])
                T23 = dh_matrix(q3, j[2])
                T34 = _inv(T12 @ T23) @ T14
                q4 = math.atan2(T34[1, 0], T34[0, 0])
                q = np.array([q1, q2, q3, q4, q5, q6])
                solutions.append(np.arctan2(np.sin(q), np.cos(q)))
    return solutions


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """Position (m) and rotation (rad) distance between two poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    c = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1.0) / 2.0
    return dp, float(math.acos(np.clip(c, -1.0, 1.0)))


_JOINT_WEIGHTS = np.array([2.0, 2.0, 1.5, 1.0, 1.0, 0.5])
_TURNS = 2 * math.pi * np.arange(-2, 3)


def _nearest_equivalent(q: np.ndarray, seed: np.ndarray, arm: ArmModel) -> np.ndarray | None:
    """Shift each angle by multiples of 2 pi towards the seed, staying inside the joint limits."""
    shifted = q[:, None] + _TURNS[None, :]
    inside = (shifted >= arm.lower_limits[:, None] - 1e-9) & (shifted <= arm.upper_limits[:, None] + 1e-9)
    if not inside.any(axis=1).all():
        return None
    distance = np.where(inside, np.abs(shifted - seed[:, None]), np.inf)
    return shifted[np.arange(len(q)), np.argmin(distance, axis=1)]


def _polish(q: np.ndarray, target: np.ndarray, base: np.ndarray, tool: np.ndarray, arm: ArmModel) -> np.ndarray:
    """Gauss-Newton steps on the 6-D pose error with a finite-difference Jacobian."""

    def residual(qq: np.ndarray) -> np.ndarray:
        T = forward_kinematics(qq, base, arm) @ tool
        dR = T[:3, :3].T @ target[:3, :3]
        w = 0.5 * np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]])
        return np.concatenate([target[:3, 3] - T[:3, 3], T[:3, :3] @ w])

    for _ in range(3):
        r = residual(q)
        if np.linalg.norm(r) < 1e-10:
            break
        J = np.empty((6, arm.dof))
        h = 1e-7
        for k in range(arm.dof):
            dq = np.zeros(arm.dof)
            dq[k] = h
            J[:, k] = (r - residual(q + dq)) / h
        q = q + np.linalg.lstsq(J, r, rcond=None)[0]
    return q


def solve_ik(
    pose: np.ndarray,
    seed: np.ndarray,
    base: np.ndarray,
    tool: np.ndarray,
    arm: ArmModel = UR5E,
    tolerance: tuple[float, float] = (1e-4, 1e-3),
    min_elbow_height: float | None = None,
) -> np.ndarray | None:
    """Joint angles (within limits, nearest the seed) that put ``tool`` (a flange offset) at ``pose``.

    ``min_elbow_height`` (world z, m) drops the branches that put the elbow or the first wrist joint
    below it: on a table-top cell those are the "elbow down" solutions that drive the forearm
    through the table, however close to the seed they are.
    """
    T06 = _inv(base) @ np.asarray(pose, dtype=float) @ _inv(tool)
    seed = np.asarray(seed, dtype=float)
    candidates = []
    for solution in flange_ik_solutions(T06, arm, wrist_singular_q6=float(seed[5])):
        nearest = _nearest_equivalent(solution, seed, arm)
        if nearest is not None:
            # Weighted distance: moving the big joints costs more than the wrist.
            candidates.append((float(np.sum(_JOINT_WEIGHTS * np.abs(nearest - seed))), nearest))
    # Nearest first, so that only the branches nearer than the answer are checked (FK: the costly part).
    for _, q in sorted(candidates, key=lambda candidate: candidate[0]):
        dp, dr = pose_error(forward_kinematics(q, base, arm) @ tool, pose)
        if dp > 1e-9 or dr > 1e-9:
            q = _polish(q, pose, base, tool, arm)
            dp, dr = pose_error(forward_kinematics(q, base, arm) @ tool, pose)
        if dp > tolerance[0] or dr > tolerance[1]:
            continue
        if np.any(q < arm.lower_limits - 1e-9) or np.any(q > arm.upper_limits + 1e-9):
            continue
        if min_elbow_height is not None:
            frames = link_frames(q, base, arm)
            if min(frames[2][2, 3], frames[3][2, 3]) < min_elbow_height:
                continue
        return q
    return None

"""Straight tool lines in joint space: the IK branch a line is followed on, for the robot and for every check.

A straight Cartesian motion keeps to the IK branch the arm starts on: each pose along the line is solved from the
last, :data:`LINE_STEP` apart, as the simulated robot interpolates it and as the UR controller's ``moveL`` follows it
(continuously, never switching branch). A check that chains IK at a few coarse poses instead can land on another
branch near a singularity (the tool passing close to the base's axis) and clear links the motion never puts there
(stress single_target 691: the checked route kept the base within 1.2 rad of its start, the executed line turned it
2.4 rad the other way, and the forearm met a box). :func:`line_joints` gives a check the robot's own branch at any
number of samples, solving more poses only where a joint turns fast.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["LINE_JUMP", "LINE_STEP", "LINE_TURN", "line_joints", "line_steps", "pose_interpolation"]

#: A straight line is followed through poses this far apart (m) ...
LINE_STEP = 0.005
#: ... and this much rotation apart (rad), whichever needs more.
LINE_TURN = 0.02
#: A joint turning more than this (rad) between two such poses means the IK left the branch: no straight line.
LINE_JUMP = 0.3

IkSolver = Callable[[np.ndarray, np.ndarray], "np.ndarray | None"]


def _slerp_matrix(R0: np.ndarray, R1: np.ndarray, s: float) -> np.ndarray:
    """Rotation a fraction ``s`` of the way from R0 to R1 (about the fixed relative axis)."""
    dR = R0.T @ R1
    angle = math.acos(float(np.clip((np.trace(dR) - 1) / 2, -1.0, 1.0)))
    if angle < 1e-9:
        return R0.copy()
    axis = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]])
    norm = np.linalg.norm(axis)
    if norm < 1e-9:  # angle ~ pi: pick the axis from the symmetric part
        w, v = np.linalg.eigh((dR + np.eye(3)) / 2)
        axis = v[:, int(np.argmax(w))]
    else:
        axis = axis / norm
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    a = s * angle
    return R0 @ (np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K)


def pose_interpolation(T0: np.ndarray, T1: np.ndarray, s: float) -> np.ndarray:
    """Straight-line position and constant-axis rotation between two poses."""
    T = np.eye(4)
    T[:3, :3] = _slerp_matrix(T0[:3, :3], T1[:3, :3], s)
    T[:3, 3] = (1 - s) * T0[:3, 3] + s * T1[:3, 3]
    return T


def line_steps(start: np.ndarray, end: np.ndarray) -> int:
    """How many :data:`LINE_STEP` / :data:`LINE_TURN` steps the straight line from pose ``start`` to ``end`` takes."""
    distance = float(np.linalg.norm(end[:3, 3] - start[:3, 3]))
    dR = start[:3, :3].T @ end[:3, :3]
    angle = math.acos(float(np.clip((np.trace(dR) - 1) / 2, -1.0, 1.0)))
    return max(1, math.ceil(max(distance / LINE_STEP, angle / LINE_TURN)))


def line_joints(
    solve: IkSolver, start: np.ndarray, end: np.ndarray, q_start: np.ndarray, samples: int | None = None
) -> list[np.ndarray] | None:
    """Joints at ``samples`` evenly spaced poses after ``start`` on the straight line to ``end`` (default: every
    step of :func:`line_steps`), on the branch of ``q_start``; None where the line has none (a pose without IK, or
    a joint turning over :data:`LINE_JUMP` within one step).

    Each pose is solved (``solve(pose, seed)``) from the one before; between two samples where a joint turns over
    :data:`LINE_JUMP` the interval is halved, down to single steps, so a few samples cost a few solves where the
    arm moves smoothly and follow the branch step by step where it turns fast.
    """
    steps = line_steps(start, end)
    one_step = 1.0 / steps

    def follow(a: float, q_a: np.ndarray, b: float) -> np.ndarray | None:
        q_b = solve(pose_interpolation(start, end, b), q_a)
        if q_b is not None and np.max(np.abs(q_b - q_a)) <= LINE_JUMP:
            return q_b
        if q_b is None or b - a <= one_step * (1.0 + 1e-9):
            return None
        middle = (a + b) / 2
        q_middle = follow(a, q_a, middle)
        return None if q_middle is None else follow(middle, q_middle, b)

    joints: list[np.ndarray] = []
    q = np.asarray(q_start, dtype=float)
    count = steps if samples is None else samples
    for k in range(1, count + 1):
        next_q = follow((k - 1) / count, q, k / count)
        if next_q is None:
            return None
        joints.append(next_q)
        q = next_q
    return joints

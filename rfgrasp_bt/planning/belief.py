"""Gaussian belief propagation with a smooth visibility model (Patil et al. 2014, Kahn et al. 2015).

Each occluded region is a Gaussian with a fixed mean; a virtual observation of the mean (H = I)
shrinks its covariance through an EKF update whose noise is ``R / delta^2``, where ``delta`` in (0, 1)
says how visible the mean is from the camera: a sigmoid of the signed distance to the view frustum,
times one sigmoid per obstacle box of how far the camera-to-mean sight line stays outside that box.
Raising the sigmoid slope in an outer loop gives gradients at the start and a sharp model at the end.

Simplifications (said here so callers know): the noise is isotropic (it grows with the squared range,
like stereo depth noise), so the EKF update keeps Sigma's eigenvectors and the planner propagates the
three eigenvalues only (:func:`ekf_update_eigenvalues`, equal to :func:`ekf_update_covariance`); the
occlusion test samples the sight line at a few points; box distances use the L-infinity lower bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = [
    "CameraModel",
    "smooth_max",
    "sigmoid",
    "box_distance",
    "frustum_distance",
    "visibility",
    "ekf_update_eigenvalues",
    "ekf_update_covariance",
]


@dataclass(frozen=True)
class CameraModel:
    """The wrist camera's view frustum (OpenCV optical frame: z forward)."""

    half_fov_x: float = math.radians(32.5)
    half_fov_y: float = math.radians(20.0)
    near: float = 0.1
    far: float = 2.0

    @classmethod
    def from_intrinsics(cls, K: np.ndarray, width: int, height: int, depth_range: tuple[float, float]) -> CameraModel:
        return cls(
            half_fov_x=math.atan(width / (2.0 * K[0, 0])),
            half_fov_y=math.atan(height / (2.0 * K[1, 1])),
            near=depth_range[0],
            far=depth_range[1],
        )


def smooth_max(values: list, sharpness: float) -> ca.SX:
    """Log-sum-exp maximum: within ``log(n) / sharpness`` above the true maximum, smooth everywhere."""
    hard = values[0]
    for v in values[1:]:
        hard = ca.fmax(hard, v)
    total = 0
    for v in values:
        total = total + ca.exp(sharpness * (v - hard))
    return hard + ca.log(total) / sharpness


def sigmoid(x: ca.SX) -> ca.SX:
    """Logistic function through tanh: no exp overflow, so no inf/inf gradients far from the frustum."""
    return 0.5 * (1.0 + ca.tanh(0.5 * x))


def box_distance(p: ca.SX, box: ca.SX, sharpness: float = 200.0) -> ca.SX:
    """Smooth lower bound of the signed distance from ``p`` to a box yawed about z (negative inside).

    ``box`` is one column of :func:`~rfgrasp_bt.planning.obstacles.boxes_matrix` (centre, half extents,
    cos and sin of the yaw). ``max_i(|l_i| - h_i)`` in the box frame: exact inside and on the faces,
    below the Euclidean distance near edges, so constraints built on it are conservative; the
    smoothing bias (``log 3 / sharpness``) is removed.
    """
    d = p - box[:3]
    c, s = box[6], box[7]
    local = [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]]
    q = [ca.sqrt(local[i] ** 2 + 1e-6) - box[3 + i] for i in range(3)]
    return smooth_max(q, sharpness) - math.log(3.0) / sharpness


def frustum_distance(p_cam: ca.SX, camera: CameraModel, sharpness: float = 100.0) -> ca.SX:
    """Smooth signed distance (m, negative inside) from a camera-frame point to the view frustum.

    The maximum of the six planes' signed distances: exact inside, a lower bound outside.
    """
    x, y, z = p_cam[0], p_cam[1], p_cam[2]
    cx, sx = math.cos(camera.half_fov_x), math.sin(camera.half_fov_x)
    cy, sy = math.cos(camera.half_fov_y), math.sin(camera.half_fov_y)
    planes = [x * cx - z * sx, -x * cx - z * sx, y * cy - z * sy, -y * cy - z * sy, camera.near - z, z - camera.far]
    return smooth_max(planes, sharpness)


def visibility(
    camera_pose: ca.SX,
    point: ca.SX,
    boxes: ca.SX,
    slope: ca.SX,
    camera: CameraModel,
    line_samples: int = 6,
    skip_box: list | None = None,
) -> ca.SX:
    """delta in (0, 1): the point is inside the frustum and the sight line misses every box.

    ``boxes`` is an 8 x B matrix (:func:`~rfgrasp_bt.planning.obstacles.boxes_matrix`). ``skip_box[b]``
    (0/1 expressions) removes box ``b`` from this point's occlusion test (a region inside a box is
    hidden by it by construction).
    """
    R = camera_pose[:3, :3]
    t = camera_pose[:3, 3]
    p_cam = ca.mtimes(R.T, point - t)
    delta = sigmoid(-slope * frustum_distance(p_cam, camera))
    for b in range(boxes.shape[1]):
        clearances = []
        for j in range(1, line_samples + 1):
            s = t + (j / (line_samples + 1.0)) * (point - t)
            clearances.append(box_distance(s, boxes[:, b]))
        clearance = -smooth_max([-c for c in clearances], 200.0)
        seen = sigmoid(slope * clearance)
        if skip_box is not None:
            seen = seen + skip_box[b] * (1.0 - seen)
        delta = delta * seen
    return delta


def ekf_update_eigenvalues(eigenvalues: ca.SX, delta: ca.SX, noise: ca.SX) -> ca.SX:
    """EKF update of Sigma's eigenvalues for H = I and noise ``noise / delta^2`` (information form)."""
    return eigenvalues / (1.0 + eigenvalues * delta**2 / noise)


def ekf_update_covariance(covariance: np.ndarray, delta: float, noise: float) -> np.ndarray:
    """Reference full-matrix EKF update Sigma - Sigma (Sigma + R)^-1 Sigma with R = noise / delta^2 I."""
    R = (noise / max(delta**2, 1e-300)) * np.eye(3)
    return covariance - covariance @ np.linalg.solve(covariance + R, covariance)

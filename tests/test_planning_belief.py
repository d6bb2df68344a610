"""Belief model: the eigenvalue EKF equals the matrix EKF; the visibility sigmoid sees, misses and occludes."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rfgrasp_bt.planning.belief import CameraModel, ekf_update_covariance, ekf_update_eigenvalues, visibility
from rfgrasp_bt.planning.obstacles import ObstacleBox, boxes_matrix, fit_boxes


def _delta(camera_pose: np.ndarray, point: np.ndarray, boxes: list[ObstacleBox], slope: float) -> float:
    B = max(1, len(boxes))
    value = visibility(ca.DM(camera_pose), ca.DM(point), ca.DM(boxes_matrix(boxes, B)), slope, CameraModel())
    return float(ca.evalf(value))


def _looking_down(position: tuple[float, float, float]) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])  # optical z points down
    pose[:3, 3] = position
    return pose


def test_eigenvalue_update_equals_matrix_ekf() -> None:
    rng = np.random.default_rng(0)
    for _ in range(10):
        A = rng.normal(size=(3, 3)) * 0.05
        sigma = A @ A.T + 1e-4 * np.eye(3)
        delta, noise = rng.uniform(0.05, 1.0), rng.uniform(1e-4, 1e-3)
        expected = ekf_update_covariance(sigma, delta, noise)
        eig = np.asarray(ca.evalf(ekf_update_eigenvalues(ca.DM(np.linalg.eigvalsh(sigma)), delta, noise))).ravel()
        np.testing.assert_allclose(np.sort(eig), np.linalg.eigvalsh(expected), rtol=1e-9, atol=1e-14)


def test_visibility_is_one_in_view_and_zero_outside() -> None:
    camera = _looking_down((0.0, 0.0, 0.5))
    assert _delta(camera, np.array([0.0, 0.0, 0.05]), [], 200.0) > 0.99
    assert _delta(camera, np.array([0.6, 0.0, 0.05]), [], 200.0) < 0.01  # far outside the 32.5 deg half FOV
    assert _delta(camera, np.array([0.0, 0.0, 0.7]), [], 200.0) < 0.01  # behind the camera
    soft = _delta(camera, np.array([0.6, 0.0, 0.05]), [], 5.0)
    assert 0.01 < soft < 0.5  # a soft slope keeps a gradient toward the frustum


def test_box_on_the_sight_line_occludes_unless_it_contains_the_point() -> None:
    camera = _looking_down((0.0, 0.0, 0.5))
    point = np.array([0.0, 0.0, 0.02])
    box = ObstacleBox(np.array([0.0, 0.0, 0.2]), np.array([0.05, 0.05, 0.05]))
    assert _delta(camera, point, [box], 200.0) < 0.01
    aside = ObstacleBox(np.array([0.2, 0.0, 0.2]), np.array([0.05, 0.05, 0.05]))
    assert _delta(camera, point, [aside], 200.0) > 0.99


def test_fit_boxes_one_box_per_object_down_to_the_table() -> None:
    rng = np.random.default_rng(0)
    a = rng.uniform([0.0, 0.0, 0.05], [0.1, 0.05, 0.12], size=(400, 3))
    b = rng.uniform([-0.3, 0.2, 0.02], [-0.2, 0.3, 0.06], size=(400, 3))
    table = np.column_stack([rng.uniform(-0.4, 0.4, 300), rng.uniform(-0.6, 0.6, 300), np.zeros(300)])
    boxes = sorted(fit_boxes(np.vstack([a, b, table])), key=lambda box: box.center[0])
    assert len(boxes) == 2
    low = boxes[1].center - boxes[1].half_extents
    high = boxes[1].center + boxes[1].half_extents
    assert low[2] == 0.0 and high[2] >= 0.12 - 1e-9
    assert np.all(low[:2] <= a[:, :2].min(axis=0)) and np.all(high[:2] >= a[:, :2].max(axis=0))
    assert np.all(high[:2] - low[:2] <= a[:, :2].max(axis=0) - a[:, :2].min(axis=0) + 0.02)


def test_fit_boxes_follows_a_wall_standing_at_an_angle() -> None:
    rng = np.random.default_rng(1)
    yaw = np.radians(30.0)
    local = rng.uniform([-0.1, -0.01, 0.02], [0.1, 0.01, 0.2], size=(800, 3))
    c, s = np.cos(yaw), np.sin(yaw)
    wall = np.column_stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1], local[:, 2]])
    (box,) = fit_boxes(wall + [0.2, 0.1, 0.0])
    assert abs(np.sin(box.yaw - yaw)) < 0.05  # the long axis is the wall's
    assert box.half_extents[1] < 0.03  # thin across the wall, not an axis-aligned box around it
    behind = np.array([0.2, 0.1, 0.05]) + 0.06 * np.array([-s, c, 0.0])
    assert box.distance(behind) > 0.0
    assert box.distance(np.array([0.2, 0.1, 0.1])) < 0.0


def test_fit_boxes_stays_square_to_a_box_seen_from_one_side_and_above() -> None:
    # A 10 x 20 x 22 cm box seen from -x and above: its front face and its top, an L of voxels.
    step = 0.01
    ys, zs = np.meshgrid(np.arange(0.065, 0.26, step), np.arange(0.02, 0.22, step))
    front = np.stack([np.full(ys.size, 0.085), ys.ravel(), zs.ravel()], axis=1)
    xs, ys = np.meshgrid(np.arange(0.085, 0.18, step), np.arange(0.065, 0.26, step))
    top = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.215)], axis=1)
    (box,) = fit_boxes(np.vstack([front, top]))
    assert abs(np.sin(2 * box.yaw)) < 1e-6, "axis-aligned, like the box (not the L's diagonal)"
    footprint = 4 * box.half_extents[0] * box.half_extents[1]
    assert footprint == pytest.approx(0.10 * 0.20, rel=0.15)
    assert box.distance(np.array([0.224, 0.159, 0.03])) > 0.03, "the space behind the box stays free"


def test_fit_boxes_splits_a_wall_seen_edge_on_whose_voxels_share_the_median() -> None:
    # Regression: a tall wall (many voxels at one x) joined to a long low rim. Most voxels sit at the
    # cluster's minimum along its long axis, so a median cut left one side empty and _oriented_box
    # raised "zero-size array to reduction operation minimum".
    step = 0.01
    wall = np.array([(0.1, y, z) for y in np.arange(0.0, 0.2, step) for z in np.arange(0.03, 0.2, step)])
    rim = np.array([(0.1 + x, 0.0, 0.03) for x in np.arange(step, 0.3, step)])
    boxes = fit_boxes(np.vstack([wall, rim]), step)
    assert len(boxes) >= 2
    points = np.vstack([wall, rim])
    assert all(min(box.distance(p) for box in boxes) <= 1e-9 for p in points), "every voxel stays inside a box"
    assert min(box.distance(np.array([0.3, 0.15, 0.05])) for box in boxes) > 0.03, "the L's inside stays free"

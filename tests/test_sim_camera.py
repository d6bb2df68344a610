"""Wrist and overhead cameras: calibrated projection, metric depth, range limits, depth noise."""

from __future__ import annotations

import numpy as np
import pytest

from rfgrasp_bt.interfaces import Camera, CameraFrame
from rfgrasp_bt.motion import top_down_pose
from rfgrasp_bt.sim import load_world

BLOCK = {
    "name": "one_block",
    "objects": [
        {"name": "block", "shape": "box", "size": [0.06, 0.06, 0.06], "position": [0.15, 0.05], "color": "red"}
    ],
}


@pytest.fixture(scope="module")
def world():
    w = load_world(BLOCK, seed=0)
    yield w
    w.close()


def _project(frame: CameraFrame, point: np.ndarray) -> tuple[float, float, float]:
    pc = frame.extrinsic @ np.array([*point, 1.0])
    uv = frame.intrinsics @ pc[:3]
    return float(uv[0] / uv[2]), float(uv[1] / uv[2]), float(pc[2])


def test_wrist_camera_is_a_camera_with_d415_like_optics(world):
    assert isinstance(world.camera, Camera)
    frame = world.camera.capture()
    assert (frame.width, frame.height) == (320, 240)
    assert frame.rgb.shape == (240, 320, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.dtype == np.float32
    h, v = world.camera.fov_deg
    assert h == pytest.approx(65.0) and 40.0 <= v <= 55.0
    assert frame.depth_range == (0.1, 2.0)
    np.testing.assert_allclose(frame.T_world_camera, world.robot.camera_pose(), atol=1e-9)


def test_known_point_projects_to_the_expected_pixel_with_the_expected_depth(world):
    # Look straight down at the block from 0.4 m above its top face.
    block = world.ground_truth.object_pose("block")[:3, 3]
    top = block + [0.0, 0.0, 0.03]
    arm = world.robot.arm
    camera_pose = top_down_pose(top + [0.0, 0.0, 0.40], 0.0)
    tool = camera_pose @ np.linalg.inv(arm.flange_to_camera) @ arm.flange_to_tool
    assert world.robot.command_tool_pose(tool)
    assert world.run_until_motion_done(10.0)
    frame = world.camera.capture()
    u, v, z = _project(frame, top)
    assert z == pytest.approx(0.40, abs=0.005)
    col, row = round(u), round(v)
    assert 0 <= col < frame.width and 0 <= row < frame.height
    assert frame.depth[row, col] == pytest.approx(z, abs=0.002)
    seg = world.camera.last_segmentation
    assert seg[row, col] == world.bodies["block"].body_id
    # A corner of the top face lands on the block's image edge (within a pixel).
    corner = top + [0.03, 0.03, 0.0]
    cu, cv, _ = _project(frame, corner)
    inside = (round(cv - 1.5 * np.sign(cv - v)), round(cu - 1.5 * np.sign(cu - u)))
    outside = (round(cv + 1.5 * np.sign(cv - v)), round(cu + 1.5 * np.sign(cu - u)))
    assert seg[inside] == world.bodies["block"].body_id
    assert seg[outside] != world.bodies["block"].body_id
    # The table around it is at the expected depth too.
    table_point = block + [0.0, 0.08, -0.03]
    tu, tv, tz = _project(frame, table_point)
    assert frame.depth[round(tv), round(tu)] == pytest.approx(tz, abs=0.002)


def test_returns_outside_the_sensor_range_are_invalid():
    with load_world(BLOCK, seed=0) as w:
        # Camera looking horizontally over the far table edge: the floor is more than 2 m away.
        look = np.eye(4)
        look[:3, :3] = np.column_stack([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
        look[:3, 3] = (0.25, 0.0, 0.55)
        arm = w.robot.arm
        assert w.robot.command_tool_pose(look @ np.linalg.inv(arm.flange_to_camera) @ arm.flange_to_tool)
        assert w.run_until_motion_done(10.0)
        frame = w.camera.capture()
        assert np.count_nonzero(frame.depth) == 0


def test_depth_noise_grows_with_the_square_of_depth():
    clean_world = load_world(BLOCK, seed=0)
    noisy_world = load_world(BLOCK, seed=0, depth_noise=0.004)
    try:
        clean, noisy = clean_world.camera.capture(), noisy_world.camera.capture()
        valid = (clean.depth > 0) & (noisy.depth > 0)
        error = (noisy.depth - clean.depth)[valid].astype(np.float64)
        expected = 0.004 * clean.depth[valid].astype(np.float64) ** 2
        assert abs(error.mean()) < 0.1 * expected.mean()
        assert np.std(error / expected) == pytest.approx(1.0, abs=0.05)
        np.testing.assert_array_equal(clean.rgb, noisy.rgb)
    finally:
        clean_world.close()
        noisy_world.close()


def test_overhead_camera_sees_the_whole_table_top_down(world):
    frame = world.render_overhead(320, 240, include_robot=False)  # wherever earlier tests left the arm
    assert frame.T_world_camera[2, 3] == pytest.approx(1.5)
    for corner in [(-0.4, -0.6, 0.0), (0.4, 0.6, 0.0), (0.4, -0.6, 0.0), (-0.4, 0.6, 0.0)]:
        u, v, z = _project(frame, np.array(corner))
        assert 0 <= u < 320 and 0 <= v < 240
        assert z == pytest.approx(1.5)
    block = world.ground_truth.object_pose("block")[:3, 3] + [0, 0, 0.03]
    u, v, z = _project(frame, block)
    assert frame.depth[round(v), round(u)] == pytest.approx(z, abs=0.003)
    u_far, v_far, _ = _project(frame, np.array([0.3, 0.0, 0.0]))
    u_left, _, _ = _project(frame, np.array([0.0, 0.3, 0.0]))
    assert v_far < 120 and u_left < 160  # image up = far edge (+x), image left = +y

"""SimWorld as a World: ticks, motions within limits, straight Cartesian lines, metrics, places, logging."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from rfgrasp_bt.interfaces import Robot, World
from rfgrasp_bt.kinematics import UR5E
from rfgrasp_bt.motion import top_down_pose
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.viz.logger import RerunLogger

EMPTY = {"name": "empty", "bins": [{"name": "bin", "position": [-0.25, -0.42]}]}


@pytest.fixture
def world():
    w = load_world(EMPTY, seed=0)
    yield w
    w.close()


def test_sim_world_implements_the_interfaces(world):
    assert isinstance(world, World)
    assert isinstance(world.robot, Robot)
    assert world.control_period == pytest.approx(0.05)
    assert world.sim_time == 0.0
    world.step()
    world.step()
    assert world.sim_time == pytest.approx(0.10)
    assert set(world.metrics()) >= {"travelled_distance", "collisions", "sim_time"}


def test_joint_motion_respects_the_scaled_velocity_limits(world):
    q0 = world.robot.joint_positions()
    target = q0 + np.array([0.6, -0.3, 0.4, 0.5, -0.5, 1.2])
    world.robot.command_joints(target)
    assert not world.robot.motion_done()
    peak = np.zeros(6)
    ticks = 0
    while not world.robot.motion_done() and ticks < 200:
        world.step()
        ticks += 1
        peak = np.maximum(peak, np.abs(world.robot.joint_velocities()))
    np.testing.assert_allclose(world.robot.joint_positions(), target, atol=5e-3)
    limit = UR5E.velocity_limits * 0.5
    assert np.all(peak <= limit * 1.1)
    expected = np.max(np.abs(target - q0) / limit)
    assert expected <= ticks * world.control_period <= expected + 0.5


def test_linear_motion_keeps_the_tool_on_a_straight_line_at_the_set_speed():
    with load_world(EMPTY, seed=0, linear_speed=0.1) as w:
        start = top_down_pose(np.array([0.1, -0.2, 0.1]), 0.0)
        assert w.robot.command_tool_pose(start)
        assert w.run_until_motion_done(10.0)
        travelled = w.metrics()["travelled_distance"]
        a = w.robot.tool_pose()[:3, 3]
        goal = top_down_pose(np.array([0.25, 0.1, 0.2]), 0.5)
        assert w.robot.command_tool_pose(goal, linear=True)
        b = goal[:3, 3]
        direction = (b - a) / np.linalg.norm(b - a)
        deviations, speeds, last = [], [], a
        while not w.robot.motion_done():
            w.step()
            x = w.robot.tool_pose()[:3, 3]
            offset = x - a
            deviations.append(np.linalg.norm(offset - (offset @ direction) * direction))
            speeds.append(np.linalg.norm(x - last) / w.control_period)
            last = x
        assert max(deviations) < 0.003
        assert max(speeds) < 0.1 * 1.15
        assert np.linalg.norm(w.robot.tool_pose()[:3, 3] - b) < 0.002
        assert w.metrics()["travelled_distance"] - travelled == pytest.approx(np.linalg.norm(b - a), rel=0.05)


def test_unreachable_poses_are_refused(world):
    far = top_down_pose(np.array([1.5, 0.0, 0.1]), 0.0)
    assert world.robot.solve_ik(far) is None
    assert world.robot.command_tool_pose(far) is False
    assert world.robot.command_tool_pose(far, linear=True) is False


def test_gripper_opens_and_closes_and_stop_holds(world):
    r = world.robot
    assert r.gripper_opening() == pytest.approx(0.085, abs=1e-3)
    r.command_gripper(0.0)
    world.run_until_motion_done(3.0)
    assert r.gripper_opening() < 0.002
    r.command_gripper(0.05)
    world.run_until_motion_done(3.0)
    assert r.gripper_opening() == pytest.approx(0.05, abs=2e-3)
    r.command_joints(r.joint_positions() + 1.0)
    for _ in range(3):
        world.step()
    r.stop()
    held = r.joint_positions()
    for _ in range(10):
        world.step()
    np.testing.assert_allclose(r.joint_positions(), held, atol=0.02)
    assert r.motion_done()


def test_places_and_independent_worlds():
    a = load_world(EMPTY, seed=0)
    b = load_world("single_target", seed=0)
    try:
        assert a.client != b.client
        places = a.places()
        assert set(places) == {"bin", "set_aside"}
        assert places["bin"].contains(np.array([-0.25, -0.42, 0.03]))
        assert not places["bin"].contains(np.array([-0.25, -0.42, 0.15]))
        a.robot.command_joints(a.robot.joint_positions() + 0.3)
        for _ in range(10):
            a.step()
        np.testing.assert_allclose(b.robot.joint_positions(), b.spec.start_joints, atol=1e-3)
    finally:
        a.close()
        b.close()
        b.close()  # closing twice is fine
    assert not p.isConnected(a.client)


def test_scene_robot_camera_and_tags_are_logged_to_rerun():
    logger, sink = RerunLogger.in_memory()
    with load_world("soft_cover", seed=0, logger=logger) as w:
        size_static = len(sink.drain_as_bytes())
        w.robot.command_joints(w.robot.joint_positions() + 0.2)
        for tick in range(5):
            logger.set_time(tick, w.sim_time)
            w.step()
        w.camera.capture()
        w.rfid.locate("E200-0000-0001")
        size_dynamic = len(sink.drain_as_bytes())
    logger.close()
    assert size_static > 20_000
    assert size_dynamic > 100_000  # the RGB and depth images


def test_a_blocked_arm_does_not_wind_up_a_lead_and_moves_on_gently_once_free():
    wall = {
        "name": "wall",
        "occluders": [{"name": "wall", "kind": "box", "size": [0.04, 0.40, 0.30], "position": [0.30, 0.0]}],
    }
    with load_world(wall, seed=0) as w:
        robot = w.robot
        assert robot.command_tool_pose(top_down_pose(np.array([0.15, 0.0, 0.15]), 0.0))
        assert w.run_until_motion_done(10.0)
        # Straight through the wall: the wrist meets it and the arm stalls against it.
        assert robot.command_tool_pose(top_down_pose(np.array([0.42, 0.0, 0.15]), 0.0), linear=True)
        lead = []
        for _ in range(60):
            w.step()
            lead.append(float(np.max(np.abs(robot.joint_positions() - robot._setpoint))))
        assert robot.tool_pose()[0, 3] < 0.28, "the wall stops the tool"
        assert max(lead) < robot.MAX_FOLLOWING_ERROR + 0.05, "the set-point waits for the blocked arm"
        robot.stop()
        assert robot.command_tool_pose(top_down_pose(np.array([0.15, 0.0, 0.40]), 0.0), linear=True)
        peak = 0.0
        while not robot.motion_done() and w.sim_time < 20.0:
            w.step()
            peak = max(peak, float(np.max(np.abs(robot.joint_velocities()))))
        assert robot.motion_done()
        assert peak <= float(np.max(UR5E.velocity_limits * 0.5)) * 1.1, "no whip once free"

"""The arm, gripper, dashboard and camera adapters against fakes of what they talk to.

The arm adapter runs against a fake of ur-rtde's Python interfaces over the simulated arm (not the
RTDE wire protocol); the dashboard and the Robotiq socket against loopback TCP servers; the camera
against librealsense's own software device fed with the simulator's frames.
"""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pytest
from hw_fakes import FakeRTDE, SimFrames, dashboard_server, robotiq_server, sim_cell
from py_trees.common import Status

from rfgrasp_bt.hw.dashboard import Dashboard
from rfgrasp_bt.hw.grippers import RobotiqSocketGripper
from rfgrasp_bt.hw.realsense import RealSenseCamera
from rfgrasp_bt.hw.ur import URArm
from rfgrasp_bt.interfaces import HardwareFault, Robot
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.skill import Skill, SkillContext


@pytest.fixture
def sim():
    world = load_world("single_target", seed=0)
    yield world
    world.close()


@pytest.fixture
def arm(sim):
    rtde = FakeRTDE(sim.robot)
    server = robotiq_server(sim.robot)
    gripper = RobotiqSocketGripper("127.0.0.1", server.port)
    arm = URArm(rtde.control, rtde.receive, gripper, sim_cell(sim))
    arm.rtde = rtde
    yield arm
    gripper.close()
    server.close()


def settle(sim, arm, ticks=200):
    for _ in range(ticks):
        sim.step()
        if arm.motion_done():
            return True
    return False


def test_the_arm_adapter_implements_the_robot_protocol_and_reads_the_arm(sim, arm):
    assert isinstance(arm, Robot)
    assert np.allclose(arm.joint_positions(), sim.robot.joint_positions())
    assert np.allclose(arm.tool_pose(), sim.robot.tool_pose(), atol=1e-6)
    assert np.allclose(arm.camera_pose(), sim.robot.camera_pose(), atol=1e-6)  # default hand-eye: the shipped mount
    assert ("setTcp", ([0.0, 0.0, 0.15, 0.0, 0.0, 0.0],)) in arm.rtde.calls


def test_moves_are_asynchronous_at_the_cells_limits_and_reach_their_targets(sim, arm):
    cell = sim_cell(sim)
    q = sim.robot.joint_positions() + np.array([0.2, -0.1, 0.1, 0.0, 0.1, 0.0])
    arm.command_joints(q)
    name, args = arm.rtde.calls[-1]
    assert name == "moveJ" and args[1:] == (cell.robot.joint_speed, cell.robot.joint_acceleration, True)
    assert not arm.motion_done()
    assert settle(sim, arm)
    assert np.allclose(arm.joint_positions(), q, atol=0.01)
    goal = arm.tool_pose()
    goal[:3, 3] += [0.05, 0.0, -0.05]
    assert arm.command_tool_pose(goal, linear=True)
    assert [c for c, _ in arm.rtde.calls if c == "moveL"] == ["moveL"]
    assert settle(sim, arm)
    assert np.allclose(arm.tool_pose()[:3, 3], goal[:3, 3], atol=0.005)
    arm.command_gripper(0.03)
    assert settle(sim, arm)
    assert abs(arm.gripper_opening() - 0.03) < 0.003


def test_stop_halts_the_arm_without_blocking(sim, arm):
    arm.command_joints(sim.robot.joint_positions() + 0.5)
    for _ in range(5):
        sim.step()
    arm.stop()
    assert arm.rtde.calls[-1] == ("stopJ", (2 * sim_cell(sim).robot.joint_acceleration, True))
    assert settle(sim, arm, 40)
    held = arm.joint_positions()
    for _ in range(20):
        sim.step()
    assert np.allclose(arm.joint_positions(), held, atol=0.01)


def test_motions_outside_the_workspace_box_are_refused(arm):
    far = arm.tool_pose()
    far[:3, 3] = [0.0, 0.0, 1.5]
    with pytest.raises(HardwareFault, match="outside the cell's workspace box"):
        arm.command_tool_pose(far)
    assert not any(c in ("moveJ", "moveL") for c, _ in arm.rtde.calls)


class _Reach(Skill):
    """A one-motion skill: command a joint move, RUNNING until done."""

    NAME = ""

    def initialise(self) -> None:
        self.ctx.robot.command_joints(self.ctx.robot.joint_positions() + 0.3)

    def update(self) -> Status:
        return Status.SUCCESS if self.ctx.robot.motion_done() else Status.RUNNING


@pytest.mark.parametrize(
    ("fault", "reason"),
    [("protective_stop", "protective stop .safety mode 3."), ("connected", "lost connection to the UR controller")],
)
def test_a_protective_stop_or_a_lost_connection_is_the_nodes_failure_with_the_reason(sim, arm, fault, reason):
    node = _Reach("reach")
    node.setup(context=SkillContext(world=SimpleNamespace(robot=arm)))
    node.tick_once()
    assert node.status == Status.RUNNING
    setattr(arm.rtde, fault, fault == "protective_stop")
    node.tick_once()
    assert node.status == Status.FAILURE
    assert "raised HardwareFault" in node.feedback_message
    assert re.search(reason, node.feedback_message)
    if fault == "protective_stop":  # halting after the stop sends nothing and raises nothing
        arm.rtde.calls.clear()
        arm.stop()
        assert not [name for name, _ in arm.rtde.calls if name.startswith("stop")]


def test_a_dry_run_reads_state_but_sends_no_motion(sim):
    rtde = FakeRTDE(sim.robot)
    server = robotiq_server(sim.robot)
    gripper = RobotiqSocketGripper("127.0.0.1", server.port)
    arm = URArm(rtde.control, rtde.receive, gripper, sim_cell(sim), dry_run=True)
    start = arm.joint_positions()
    arm.command_joints(start + 0.2)
    assert arm.command_tool_pose(arm.tool_pose(), linear=True)
    arm.command_gripper(0.0)
    assert arm.motion_done()
    arm.stop()
    for _ in range(10):
        sim.step()
    assert [kind for kind, _ in arm.commanded] == ["moveJ", "moveL", "gripper"]
    assert not any(c in ("moveJ", "moveL", "stopJ") for c, _ in rtde.calls)
    assert np.allclose(arm.joint_positions(), start, atol=1e-3)
    assert not any(line.startswith("SET POS") for line in server.lines)
    gripper.close()
    server.close()


def test_the_dashboard_preflight_reports_why_the_arm_cannot_start():
    state = {"robotmode": "RUNNING", "safetystatus": "NORMAL", "remote": "true"}
    server = dashboard_server(state)
    dashboard = Dashboard("127.0.0.1", server.port)
    dashboard.preflight()
    state["safetystatus"] = "PROTECTIVE_STOP"
    with pytest.raises(HardwareFault, match="safety status is PROTECTIVE_STOP"):
        dashboard.preflight()
    dashboard.unlock_protective_stop()
    assert state["safetystatus"] == "NORMAL"
    state["remote"] = "false"
    with pytest.raises(HardwareFault, match="local control"):
        dashboard.preflight()
    state["robotmode"] = "POWER_OFF"
    with pytest.raises(HardwareFault, match="robot mode is POWER_OFF"):
        dashboard.preflight()
    dashboard.close()
    server.answer = lambda line: None  # a dashboard that stops answering: a fault within the timeout
    silent = Dashboard("127.0.0.1", server.port, timeout=0.3)
    with pytest.raises(HardwareFault, match="did not answer"):
        silent.robot_mode()
    silent.close()
    server.close()


def test_the_camera_adapter_aligns_a_realsense_frameset_and_poses_it(sim, arm):
    frames = SimFrames(sim.camera)
    camera = RealSenseCamera(frames, 0.001, arm.camera_pose, lambda: sim.sim_time, timeout=0.5)
    truth = sim.camera.capture()
    frame = camera.capture()
    assert np.allclose(camera.intrinsics, sim.camera.intrinsics)
    assert frame.rgb.shape == truth.rgb.shape and frame.rgb.dtype == np.uint8
    assert np.array_equal(frame.rgb, truth.rgb)
    both = (frame.depth > 0) & (truth.depth > 0)
    assert both.mean() > 0.8  # alignment reprojects depth: a few pixels fall in holes
    assert np.median(np.abs(frame.depth[both] - truth.depth[both])) < 0.002  # millimetre depth units
    assert np.allclose(frame.T_world_camera, sim.robot.camera_pose())
    frames.silent = True
    with pytest.raises(HardwareFault, match="RealSense"):
        camera.capture()
    frames.stop()


@pytest.mark.slow
def test_a_dry_run_plans_and_logs_but_never_moves_the_arm(tmp_path):
    """The servo on the adapters in dry-run: plans are made and their motions logged, none is sent."""
    from hw_fakes import BEHIND_BOX, fake_cell_world, servo_tree

    from rfgrasp_bt.runtime import RunLimits, run_tree
    from rfgrasp_bt.viz.logger import RerunLogger

    tree = servo_tree(tmp_path)
    logger, _ = RerunLogger.in_memory()
    world = fake_cell_world(load_world(BEHIND_BOX, seed=0), dry_run=True, logger=logger)
    start = world.robot.joint_positions()
    try:
        result = run_tree(tree, world, limits=RunLimits(max_ticks=40), logger=logger)
        assert result.status == "LIMIT" and result.metrics["replans"] >= 1
        assert result.metrics["dry_run_commands"] >= 1
        assert not any(name in ("moveJ", "moveL", "stopJ") for name, _ in world.fakes["rtde"].calls)
        assert np.allclose(world.robot.joint_positions(), start, atol=2e-3)
    finally:
        world.close()


def test_a_tool_output_gripper_switches_the_output_and_reports_the_commanded_state():
    from rfgrasp_bt.hw.grippers import ToolIOGripper

    class IO:  # rtde_io.RTDEIOInterface.setToolDigitalOut(output_id, signal_level) -> bool
        def __init__(self):
            self.calls, self.accept = [], True

        def setToolDigitalOut(self, output, level):  # noqa: N802 - ur-rtde's name
            self.calls.append((output, level))
            return self.accept

    io = IO()
    gripper = ToolIOGripper(io, output=1)
    gripper.move(0.0)
    assert io.calls == [(1, True)] and gripper.opening() == 0.0 and gripper.settled()
    gripper.move(0.085)
    assert io.calls[-1] == (1, False) and gripper.opening() == pytest.approx(0.085)
    io.accept = False
    with pytest.raises(HardwareFault, match="refused tool digital output 1"):
        gripper.move(0.0)

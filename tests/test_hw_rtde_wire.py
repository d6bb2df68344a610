"""ur-rtde's own receive interface against an RTDE server fake on 127.0.0.1:30004 (the RTDE wire protocol).

The control side (``RTDEControlInterface``: it uploads a URScript and talks to it through RTDE
registers) has no wire fake: the arm's commands are tested against ``hw_fakes.FakeRTDE``'s classes.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from hw_fakes import BEHIND_BOX, FakeRTDE, robotiq_server, sim_cell
from rtde_fake import EMERGENCY_STOPPED, PROTECTIVE_STOPPED, SAFETY_PROTECTIVE_STOP, RTDEServerFake

from rfgrasp_bt.hw.grippers import RobotiqSocketGripper
from rfgrasp_bt.hw.ur import URArm
from rfgrasp_bt.interfaces import HardwareFault
from rfgrasp_bt.sim import load_world

rtde_receive = pytest.importorskip("rtde_receive", reason="ur-rtde is part of the [hw] extra")
pytestmark = pytest.mark.xdist_group("rtde_port_30004")  # ur-rtde's receive interface has no port option

Q = [0.1, -1.2, 1.3, -1.5, -1.57, 0.2]
TCP = [0.3, -0.2, 0.4, 0.0, 3.14, 0.0]


@pytest.fixture
def controller():
    fake = RTDEServerFake()
    yield fake
    fake.close()


def _until(condition, timeout: float = 2.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.005)
    return False


def test_ur_rtde_reads_joints_pose_and_safety_state_over_the_wire(controller) -> None:
    controller.publish(Q, TCP)
    receive = rtde_receive.RTDEReceiveInterface("127.0.0.1")
    try:
        assert controller.packets_served >= 4  # protocol version, controller version, output recipe, start
        assert _until(lambda: np.allclose(receive.getActualQ(), Q))
        assert np.allclose(receive.getActualTCPPose(), TCP)
        assert receive.isConnected() and not receive.isProtectiveStopped() and not receive.isEmergencyStopped()
        controller.publish([0.2] * 6, TCP, PROTECTIVE_STOPPED, SAFETY_PROTECTIVE_STOP)
        assert _until(receive.isProtectiveStopped)
        assert receive.getSafetyMode() == SAFETY_PROTECTIVE_STOP and np.allclose(receive.getActualQ(), 0.2)
        controller.publish(Q, TCP, EMERGENCY_STOPPED)
        assert _until(receive.isEmergencyStopped)
        controller.close()  # the cable is pulled
        assert _until(lambda: not receive.isConnected())
    finally:
        receive.disconnect()


def test_the_arm_adapter_reads_the_arm_through_ur_rtde_and_fails_with_the_reason(controller) -> None:
    """URArm over the real receive interface (its commands over FakeRTDE): state, a protective stop, a lost link."""
    sim = load_world(BEHIND_BOX, seed=0)
    robotiq = robotiq_server(sim.robot)
    classes = FakeRTDE(sim.robot)
    receive = None
    try:
        cell = sim_cell(sim)
        receive = rtde_receive.RTDEReceiveInterface("127.0.0.1")
        arm = URArm(classes.control, receive, RobotiqSocketGripper("127.0.0.1", robotiq.port), cell)  # sets the TCP
        state = (classes.receive.getActualQ(), classes.receive.getActualTCPPose())  # what the arm's controller has
        controller.publish(*state)
        assert _until(lambda: np.allclose(receive.getActualQ(), state[0]))
        assert np.allclose(arm.joint_positions(), sim.robot.joint_positions(), atol=1e-9)
        assert np.allclose(arm.tool_pose(), sim.robot.tool_pose(), atol=1e-6)
        controller.publish(*state, PROTECTIVE_STOPPED, SAFETY_PROTECTIVE_STOP)
        assert _until(receive.isProtectiveStopped)
        with pytest.raises(HardwareFault, match=r"protective stop \(safety mode 3\)"):
            arm.joint_positions()
        arm.stop()  # a stopped arm is halted by its controller already: nothing to send, no second fault
        controller.publish(*state)
        assert _until(lambda: not receive.isProtectiveStopped())
        controller.close()
        assert _until(lambda: not receive.isConnected())
        with pytest.raises(HardwareFault, match="lost connection to the UR controller at 127.0.0.1"):
            arm.tool_pose()
    finally:
        if receive is not None:
            receive.disconnect()
        robotiq.close()
        sim.close()

"""A real work cell as a :class:`~rfgrasp_bt.interfaces.World`: the ``ur`` world of ``rfgrasp run --world``.

The cell moves on its own clock, so it always runs under the real-time runtime
(:mod:`rfgrasp_bt.realtime`): :meth:`CellWorld.step` does no waiting, it only measures (tool travel)
and, in a dry run, logs the motions that were not sent. ``sim_time`` is wall time since the cell was
opened (the protocol's name for the world's clock).

:func:`open_cell_world` checks the arm through the dashboard server, then connects the gripper, the
arm (ur-rtde), the camera (pyrealsense2) and the RFID reader (LLRP); whatever fails is a
:class:`~rfgrasp_bt.interfaces.HardwareFault` naming the device, and what was already open is closed.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rfgrasp_bt.interfaces import Camera, HardwareFault, Place, RFIDReader, Robot
from rfgrasp_bt.viz.logger import NULL_LOGGER, RerunLogger

from .cell import CellConfig, load_cell
from .realsense import RealSenseCamera
from .rfid import LLRPRFIDReader
from .ur import URArm

__all__ = ["CellWorld", "open_cell_world"]


class CellWorld:
    """The arm, camera and reader of one cell, closed together."""

    def __init__(
        self,
        cell: CellConfig,
        robot: URArm,
        camera: RealSenseCamera,
        rfid: LLRPRFIDReader,
        logger: RerunLogger = NULL_LOGGER,
        closers: tuple[Callable[[], None], ...] = (),
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.cell = cell
        self.arm = robot
        #: the protocol types: mypy checks here that each adapter implements its protocol
        self.robot: Robot = robot
        self.camera: Camera = camera
        self.rfid: RFIDReader = rfid
        self._devices = (camera, rfid)
        self._logger = logger
        self._closers = closers
        self._clock = clock
        self._start = clock()
        self._travelled = 0.0
        self._last_tip = robot.tool_pose()[:3, 3]
        self._logged_commands = 0

    @property
    def control_period(self) -> float:
        return self.cell.control_period

    @property
    def sim_time(self) -> float:
        return self._clock() - self._start

    def step(self) -> None:
        """Measure; a device fault is not raised here but at the next skill's call (its node's FAILURE)."""
        try:
            tip = self.robot.tool_pose()[:3, 3]
        except HardwareFault:
            return
        self._travelled += float(np.linalg.norm(tip - self._last_tip))
        self._last_tip = tip
        commanded = self.arm.commanded
        if self.arm.dry_run and len(commanded) > self._logged_commands:
            import rerun as rr

            for kind, target in commanded[self._logged_commands :]:
                self._logger.log("dry_run/commands", rr.TextLog(f"not sent: {kind} {np.round(target, 4).tolist()}"))
            self._logged_commands = len(commanded)

    def places(self) -> dict[str, Place]:
        return dict(self.cell.places)

    def metrics(self) -> dict[str, float]:
        return {"travelled_distance": self._travelled, "dry_run_commands": float(len(self.arm.commanded))}

    def close(self) -> None:
        """Stop the arm, then close every device (each one even when another fails).

        An arm that faulted (protective stop, lost connection) has been stopped by its controller: the
        stop's own fault is not raised again.
        """
        try:
            with contextlib.suppress(HardwareFault):
                self.robot.stop()
        finally:
            camera, rfid = self._devices
            for close in (*self._closers, camera.close, rfid.close, self.arm.disconnect):
                with contextlib.suppress(Exception):  # closing the rest matters more than this one's error
                    close()


def open_cell_world(config: str | Path, logger: RerunLogger = NULL_LOGGER, dry_run: bool = False) -> CellWorld:
    """Connect the devices of a cell file (``docs/hardware.md``) and return its world."""
    from .dashboard import Dashboard
    from .grippers import RobotiqSocketGripper, ToolIOGripper
    from .llrp import LLRPReader
    from .realsense import connect_realsense
    from .ur import connect_ur

    cell = load_cell(config)
    opened: list[Callable[[], None]] = []
    try:
        dashboard = Dashboard(cell.robot.host)
        opened.append(dashboard.close)
        if not dry_run:  # a dry run only reads: it may look at an arm that is not ready to move
            dashboard.preflight()
        gripper: Any
        if cell.robot.gripper == "robotiq_socket":
            gripper = RobotiqSocketGripper(cell.robot.host, cell.robot.gripper_port)
            opened.append(gripper.close)
        else:
            import rtde_io

            gripper = ToolIOGripper(rtde_io.RTDEIOInterface(cell.robot.host), cell.robot.gripper_digital_out)
        robot = connect_ur(cell, gripper, dry_run=dry_run)
        opened.append(robot.disconnect)
        clock = time.monotonic
        camera = connect_realsense(cell.camera, robot.camera_pose, clock)
        opened.append(camera.close)
        reader = LLRPReader(cell.rfid.host, tuple(a.id for a in cell.rfid.antennas), cell.rfid.port)
        opened.append(reader.close)
    except BaseException:
        for close in reversed(opened):
            close()
        raise
    rfid = LLRPRFIDReader(reader, cell, clock)
    return CellWorld(cell, robot, camera, rfid, logger, closers=(dashboard.close,), clock=clock)

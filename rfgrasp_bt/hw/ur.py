"""The arm: a UR e-series robot through ur-rtde, as a :class:`~rfgrasp_bt.interfaces.Robot`.

The transport boundary is ur-rtde's own Python objects, handed in: an ``RTDEControlInterface``
(``moveJ``/``moveL`` with ``asynchronous=True``, ``stopJ``/``stopL``, ``getInverseKinematics``,
``getAsyncOperationProgress``, ``isConnected``, ``setTcp``) and an ``RTDEReceiveInterface``
(``getActualQ``, ``getActualTCPPose``, ``isProtectiveStopped``, ``isEmergencyStopped``,
``getSafetyMode``, ``isConnected``), the method names and meanings ur-rtde documents. Every call first
checks the controller: a protective or emergency stop, or a lost connection, raises
:class:`~rfgrasp_bt.interfaces.HardwareFault` (the calling node fails with the reason), as does any
``RuntimeError`` ur-rtde raises. Motions are checked against the cell's workspace box before they
are sent. ``dry_run`` reads state but sends no motion (commanded targets are recorded instead).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any, Protocol, TypeVar

import numpy as np
from scipy.spatial.transform import Rotation

from rfgrasp_bt.interfaces import HardwareFault
from rfgrasp_bt.kinematics import UR5E
from rfgrasp_bt.sim.urdf import ARM_JOINT_NAMES

from .cell import CellConfig

__all__ = ["URArm", "Gripper", "pose_to_ur", "ur_to_pose", "connect_ur"]

T = TypeVar("T")


class Gripper(Protocol):
    """A parallel-jaw gripper: commanded without blocking, opening in metres."""

    def move(self, opening: float) -> None: ...

    def opening(self) -> float: ...

    def settled(self) -> bool: ...

    def stop(self) -> None: ...


def pose_to_ur(pose: np.ndarray) -> list[float]:
    """4x4 pose -> UR's ``[x, y, z, rx, ry, rz]`` (axis-angle)."""
    return [*map(float, pose[:3, 3]), *map(float, Rotation.from_matrix(pose[:3, :3]).as_rotvec())]


def ur_to_pose(vector: Any) -> np.ndarray:
    """UR's ``[x, y, z, rx, ry, rz]`` -> 4x4 pose."""
    v = np.asarray(vector, dtype=float)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(v[3:6]).as_matrix()
    T[:3, 3] = v[:3]
    return T


class URArm:
    """:class:`~rfgrasp_bt.interfaces.Robot` over ur-rtde's control and receive interfaces."""

    def __init__(self, control: Any, receive: Any, gripper: Gripper, cell: CellConfig, dry_run: bool = False) -> None:
        self._control, self._receive, self._gripper = control, receive, gripper
        self._cell = cell
        self._base = cell.robot.base_pose
        self._base_inv = np.linalg.inv(self._base)
        self._tcp = ur_to_pose(cell.robot.tcp)
        self.dry_run = dry_run
        #: dry run: the motions that would have been sent, as (kind, target)
        self.commanded: list[tuple[str, np.ndarray]] = []
        self._call(lambda: control.setTcp(list(cell.robot.tcp)))

    # Faults ------------------------------------------------------------------------------------------

    def _call(self, fn: Callable[[], T]) -> T:
        """Check the controller, then call ur-rtde; its errors and a stopped arm are HardwareFaults."""
        host = self._cell.robot.host
        try:
            if not (self._receive.isConnected() and self._control.isConnected()):
                raise HardwareFault(f"lost connection to the UR controller at {host}")
            if self._receive.isEmergencyStopped():
                raise HardwareFault(f"the UR arm at {host} is emergency-stopped")
            if self._receive.isProtectiveStopped():
                mode = self._receive.getSafetyMode()
                raise HardwareFault(
                    f"the UR arm at {host} is in a protective stop (safety mode {mode}); clear it on the "
                    "pendant or with the dashboard's 'unlock protective stop'"
                )
            return fn()
        except RuntimeError as exc:
            if isinstance(exc, HardwareFault):
                raise
            raise HardwareFault(f"ur-rtde ({host}): {exc}") from exc

    # Robot protocol ----------------------------------------------------------------------------------

    @property
    def joint_names(self) -> tuple[str, ...]:
        return ARM_JOINT_NAMES

    def joint_positions(self) -> np.ndarray:
        return np.asarray(self._call(self._receive.getActualQ), dtype=float)

    def _flange_in_base(self) -> np.ndarray:
        return ur_to_pose(self._call(self._receive.getActualTCPPose)) @ np.linalg.inv(self._tcp)

    def tool_pose(self) -> np.ndarray:
        return self._base @ self._flange_in_base() @ UR5E.flange_to_tool

    def camera_pose(self) -> np.ndarray:
        return self._base @ self._flange_in_base() @ self._cell.camera.hand_eye

    def _controller_tcp(self, tool_pose: np.ndarray) -> list[float]:
        """The controller's TCP target (base frame) that puts the project's tool frame at ``tool_pose``."""
        flange = self._base_inv @ tool_pose @ np.linalg.inv(UR5E.flange_to_tool)
        return pose_to_ur(flange @ self._tcp)

    def _check_workspace(self, tool_position: np.ndarray, what: str) -> None:
        if not self._cell.in_workspace(tool_position):
            where = np.round(tool_position, 3).tolist()
            raise HardwareFault(f"{what}: the tool would be at {where}, outside the cell's workspace box")

    def solve_ik(self, pose: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray | None:
        target = self._controller_tcp(pose)
        qnear = list(map(float, self.joint_positions() if seed is None else seed))
        if not self._call(lambda: self._control.getInverseKinematicsHasSolution(target, qnear)):
            return None
        return np.asarray(self._call(lambda: self._control.getInverseKinematics(target, qnear)), dtype=float)

    def command_joints(self, q_target: np.ndarray) -> None:
        from rfgrasp_bt.kinematics import tool_pose

        q = [float(v) for v in q_target]
        self._check_workspace(tool_pose(np.asarray(q), self._base)[:3, 3], "joint move refused")
        if self.dry_run:
            self.commanded.append(("moveJ", np.asarray(q)))
            return
        r = self._cell.robot
        self._send(lambda: self._control.moveJ(q, r.joint_speed, r.joint_acceleration, True), "moveJ")

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        self._check_workspace(pose[:3, 3], "tool move refused")
        if not linear:
            q = self.solve_ik(pose)
            if q is None:
                return False
            self.command_joints(q)
            return True
        if self.solve_ik(pose) is None:
            return False
        target = self._controller_tcp(pose)
        if self.dry_run:
            self.commanded.append(("moveL", np.asarray(target)))
            return True
        r = self._cell.robot
        self._send(lambda: self._control.moveL(target, r.tool_speed, r.tool_acceleration, True), "moveL")
        return True

    def _send(self, fn: Callable[[], Any], what: str) -> None:
        if self._call(fn) is False:
            raise HardwareFault(f"the UR controller refused {what} (is the arm in remote control, program running?)")

    def motion_done(self) -> bool:
        arm_done = self.dry_run or self._call(self._control.getAsyncOperationProgress) < 0
        return bool(arm_done and self._gripper.settled())

    def command_gripper(self, opening: float) -> None:
        if self.dry_run:
            self.commanded.append(("gripper", np.array([opening])))
            return
        self._gripper.move(float(opening))

    def gripper_opening(self) -> float:
        return float(self._gripper.opening())

    def stop(self) -> None:
        """Decelerate at the cell's joint acceleration without blocking the tick, and stop the gripper.

        An arm in a protective or emergency stop is already halted by its controller: nothing to send
        (so halting a tree after such a stop does not fault again).
        """
        if self.dry_run:
            return
        with contextlib.suppress(RuntimeError):
            if self._receive.isProtectiveStopped() or self._receive.isEmergencyStopped():
                return
        self._call(lambda: self._control.stopJ(self._cell.robot.joint_acceleration * 2, True))
        self._gripper.stop()

    def disconnect(self) -> None:
        for interface in (self._control, self._receive):
            with contextlib.suppress(RuntimeError):
                interface.disconnect()


def connect_ur(cell: CellConfig, gripper: Gripper, dry_run: bool = False) -> URArm:
    """Connect ur-rtde's interfaces to the cell's controller (imports ``rtde_control`` only now)."""
    try:
        import rtde_control
        import rtde_receive
    except ImportError as exc:
        raise HardwareFault(f"ur-rtde is not installed ({exc}): pip install 'rfgrasp-bt[hw]'") from exc
    try:
        receive = rtde_receive.RTDEReceiveInterface(cell.robot.host)
        control = rtde_control.RTDEControlInterface(cell.robot.host)
    except RuntimeError as exc:
        raise HardwareFault(f"cannot connect to the UR controller at {cell.robot.host}: {exc}") from exc
    return URArm(control, receive, gripper, cell, dry_run=dry_run)

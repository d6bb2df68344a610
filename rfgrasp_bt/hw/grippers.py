"""Grippers on the UR tool flange: a Robotiq 2F-85 through its URCap socket, or a tool digital output.

Robotiq's URCap serves ASCII commands on TCP 63352: ``SET ACT 1`` / ``SET GTO 1`` (activate, go),
``SET POS n`` (0 open .. 255 closed), ``SET SPE n`` / ``SET FOR n``, ``GET POS``, ``GET OBJ``
(0 moving, 1 or 2 stopped on an object, 3 at the requested position); each ``SET`` answers ``ack``.
The jaw opening is taken as linear in the position register (0.085 m at 0, 0 at 255), a
simplification of the 2F-85's finger linkage (a few millimetres off mid-stroke).
"""

from __future__ import annotations

from typing import Any

from rfgrasp_bt.interfaces import HardwareFault
from rfgrasp_bt.kinematics import GRIPPER

from .linesocket import LineSocket

__all__ = ["RobotiqSocketGripper", "ToolIOGripper"]

STROKE = GRIPPER.stroke


class RobotiqSocketGripper:
    """:class:`~rfgrasp_bt.hw.ur.Gripper` over the Robotiq URCap's socket (activates on connect)."""

    def __init__(self, host: str, port: int = 63352, timeout: float = 2.0, speed: int = 255, force: int = 100) -> None:
        self._line = LineSocket(host, port, "Robotiq gripper socket", timeout)
        for command in ("SET ACT 1", f"SET SPE {speed}", f"SET FOR {force}", "SET GTO 1"):
            self._set(command)

    def _set(self, command: str) -> None:
        answer = self._line.ask(command)
        if answer != "ack":
            raise HardwareFault(f"{self._line.what}: '{command}' answered {answer!r}")

    def _get(self, register: str) -> int:
        answer = self._line.ask(f"GET {register}")
        name, _, value = answer.partition(" ")
        if name != register or not value.strip().isdigit():
            raise HardwareFault(f"{self._line.what}: 'GET {register}' answered {answer!r}")
        return int(value)

    def move(self, opening: float) -> None:
        position = round(255 * (1.0 - min(max(opening, 0.0), STROKE) / STROKE))
        self._set(f"SET POS {position}")

    def opening(self) -> float:
        return STROKE * (1.0 - self._get("POS") / 255)

    def settled(self) -> bool:
        return self._get("OBJ") != 0

    def stop(self) -> None:
        self._set(f"SET POS {self._get('POS')}")

    def close(self) -> None:
        self._line.close()


class ToolIOGripper:
    """A gripper switched by a UR tool digital output (``rtde_io.RTDEIOInterface.setToolDigitalOut``).

    It only opens or closes and reports nothing back: :meth:`opening` is the commanded state, and a
    move counts as settled at once. Grasp checks then rest on RF (``verify_rfid_moved``), not on the jaw.
    """

    def __init__(self, io: Any, output: int = 0) -> None:
        self._io, self._output = io, output
        self._opening = STROKE

    def move(self, opening: float) -> None:
        closed = opening < STROKE / 2
        if self._io.setToolDigitalOut(self._output, closed) is False:
            raise HardwareFault(f"the UR controller refused tool digital output {self._output}")
        self._opening = 0.0 if closed else STROKE

    def opening(self) -> float:
        return self._opening

    def settled(self) -> bool:
        return True

    def stop(self) -> None:
        """Nothing to stop: the output is already where it was set."""

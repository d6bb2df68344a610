"""The UR dashboard server (TCP 29999): the pre-flight check of a cell and clearing a protective stop.

Commands and answers as Universal Robots documents them for e-series (PolyScope 5): ``robotmode``
-> ``Robotmode: RUNNING``, ``safetystatus`` -> ``Safetystatus: NORMAL``, ``is in remote control``
-> ``true``, ``unlock protective stop`` -> ``Protective stop releasing``, ``close safety popup``.
"""

from __future__ import annotations

from rfgrasp_bt.interfaces import HardwareFault

from .linesocket import LineSocket

__all__ = ["DASHBOARD_PORT", "Dashboard"]

DASHBOARD_PORT = 29999


class Dashboard:
    """A dashboard connection; every answer arrives within the socket's timeout."""

    def __init__(self, host: str, port: int = DASHBOARD_PORT, timeout: float = 2.0) -> None:
        self._line = LineSocket(host, port, "UR dashboard server", timeout)
        greeting = self._line.read_line()
        if "Dashboard" not in greeting:
            raise HardwareFault(f"{self._line.what} greeted with {greeting!r}, not the dashboard server")

    def _value(self, command: str, prefix: str) -> str:
        answer = self._line.ask(command)
        head, _, value = answer.partition(":")
        if head.strip().lower() != prefix.lower():
            raise HardwareFault(f"{self._line.what}: '{command}' answered {answer!r}")
        return value.strip()

    def robot_mode(self) -> str:
        return self._value("robotmode", "Robotmode")

    def safety_status(self) -> str:
        return self._value("safetystatus", "Safetystatus")

    def remote_control(self) -> bool:
        return self._line.ask("is in remote control").strip().lower() == "true"

    def preflight(self) -> None:
        """Refuse to start unless the arm runs, is safe and obeys remote commands (the reason if not)."""
        mode, safety = self.robot_mode(), self.safety_status()
        if mode != "RUNNING":
            raise HardwareFault(f"the UR arm's robot mode is {mode}, not RUNNING (power on and release the brakes)")
        if safety != "NORMAL":
            raise HardwareFault(f"the UR arm's safety status is {safety}, not NORMAL")
        if not self.remote_control():
            raise HardwareFault("the UR arm is in local control: switch the pendant to remote control")

    def unlock_protective_stop(self) -> None:
        """Release a protective stop (the controller refuses within 5 s of the stop)."""
        answer = self._line.ask("unlock protective stop")
        if not answer.lower().startswith("protective stop releasing"):
            raise HardwareFault(f"the protective stop was not released: {answer!r}")
        self._line.ask("close safety popup")

    def close(self) -> None:
        self._line.close()

"""A text-line TCP client with timeouts: the UR dashboard server and the Robotiq URCap socket speak it.

Every wait is bounded (``timeout``): a device that stops answering is a
:class:`~rfgrasp_bt.interfaces.HardwareFault`, never a hang.
"""

from __future__ import annotations

import socket

from rfgrasp_bt.interfaces import HardwareFault

__all__ = ["LineSocket"]


class LineSocket:
    """One TCP connection exchanging ``\\n``-terminated ASCII lines."""

    def __init__(self, host: str, port: int, what: str, timeout: float = 2.0) -> None:
        self.what = f"{what} at {host}:{port}"
        try:
            self._sock = socket.create_connection((host, port), timeout=timeout)
        except OSError as exc:
            raise HardwareFault(f"cannot connect to the {self.what}: {exc}") from exc
        self._sock.settimeout(timeout)
        self._buffer = b""

    def read_line(self) -> str:
        while b"\n" not in self._buffer:
            try:
                chunk = self._sock.recv(4096)
            except OSError as exc:  # timeouts included
                raise HardwareFault(f"the {self.what} did not answer: {exc}") from exc
            if not chunk:
                raise HardwareFault(f"lost connection to the {self.what}")
            self._buffer += chunk
            if len(self._buffer) > 65536:
                raise HardwareFault(f"the {self.what} sent an over-long line")
        line, _, self._buffer = self._buffer.partition(b"\n")
        return line.decode("ascii", errors="replace").strip()

    def ask(self, command: str) -> str:
        """Send one command line and return the one-line answer."""
        try:
            self._sock.sendall(command.encode("ascii") + b"\n")
        except OSError as exc:
            raise HardwareFault(f"lost connection to the {self.what}: {exc}") from exc
        return self.read_line()

    def close(self) -> None:
        self._sock.close()

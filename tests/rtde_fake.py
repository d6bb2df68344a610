"""A UR controller's RTDE output stream on loopback, for ur-rtde's own ``RTDEReceiveInterface`` to connect to.

It speaks RTDE protocol version 2 as the RTDE guide of Universal Robots describes it: each packet is
``>HB`` (size including the header, type) and a payload; the client requests the protocol version
(``V``), asks the controller's version (``v``: 5.11, an e-series, so the client asks for 500 Hz), sets
up its output recipe (``O``: the frequency and the variable names; the answer is a recipe id and one
type per name, ``NOT_FOUND`` for a name the controller lacks), starts (``S``) and then receives data
packages (``U``: the recipe id and the values, big-endian) until it pauses (``P``) or hangs up.

ur-rtde keeps the interpreter locked while it connects, so the server runs in a child process; the
test publishes the arm's state through shared memory (:meth:`RTDEServerFake.publish`).
"""

from __future__ import annotations

import multiprocessing
import socket
import struct
import threading
import time
from collections.abc import Sequence
from typing import Any

#: Every output variable ur-rtde 1.6.5's receive interface asks for, with its RTDE type.
OUTPUT_TYPES: dict[str, str] = {
    "timestamp": "DOUBLE",
    **{
        name: "VECTOR6D"
        for name in (
            "target_q",
            "target_qd",
            "target_qdd",
            "target_current",
            "target_moment",
            "actual_q",
            "actual_qd",
            "actual_current",
            "joint_control_output",
            "actual_TCP_pose",
            "actual_TCP_speed",
            "actual_TCP_force",
            "target_TCP_pose",
            "target_TCP_speed",
            "joint_temperatures",
            "actual_joint_voltage",
            "ft_raw_wrench",
            "payload_inertia",
        )
    },
    "actual_digital_input_bits": "UINT64",
    "actual_digital_output_bits": "UINT64",
    "actual_execution_time": "DOUBLE",
    "robot_mode": "INT32",
    "joint_mode": "VECTOR6INT32",
    "safety_mode": "INT32",
    "actual_tool_accelerometer": "VECTOR3D",
    "payload_cog": "VECTOR3D",
    "runtime_state": "UINT32",
    "robot_status_bits": "UINT32",
    "safety_status_bits": "UINT32",
    **{
        name: "DOUBLE"
        for name in (
            "speed_scaling",
            "target_speed_fraction",
            "actual_momentum",
            "actual_main_voltage",
            "actual_robot_voltage",
            "actual_robot_current",
            "standard_analog_input0",
            "standard_analog_input1",
            "standard_analog_output0",
            "standard_analog_output1",
            "payload",
        )
    },
    **{f"output_int_register_{i}": "INT32" for i in range(48)},
    **{f"output_double_register_{i}": "DOUBLE" for i in range(48)},
}
_FORMATS = {
    "DOUBLE": "d",
    "VECTOR6D": "6d",
    "VECTOR3D": "3d",
    "UINT64": "Q",
    "UINT32": "I",
    "INT32": "i",
    "VECTOR6INT32": "6i",
}
#: RTDE's safety status bits (the RTDE guide): what ur-rtde's isProtectiveStopped / isEmergencyStopped read.
PROTECTIVE_STOPPED = 1 << 2
EMERGENCY_STOPPED = 1 << 7
#: RTDE's safety modes: 1 normal, 3 protective stop.
SAFETY_NORMAL, SAFETY_PROTECTIVE_STOP = 1, 3
#: The shared state: actual_q (6), actual_TCP_pose (6), safety status bits, safety mode.
_STATE = 14


def _packet(kind: str, payload: bytes) -> bytes:
    return struct.pack(">HB", 3 + len(payload), ord(kind)) + payload


def _values(name: str, state: Sequence[float], started: float) -> tuple[Any, ...]:
    """One variable's values from the published state (what the fake does not model reads as a resting arm)."""
    if name == "timestamp":
        return (time.monotonic() - started,)
    if name in ("actual_q", "target_q"):
        return tuple(state[0:6])
    if name in ("actual_TCP_pose", "target_TCP_pose"):
        return tuple(state[6:12])
    if name == "safety_status_bits":
        return (int(state[12]),)
    if name == "safety_mode":
        return (int(state[13]),)
    if name == "robot_mode":
        return (7,)  # running
    if name == "runtime_state":
        return (2,)  # playing
    if name in ("speed_scaling", "target_speed_fraction"):
        return (1.0,)
    count = {"VECTOR6D": 6, "VECTOR3D": 3, "VECTOR6INT32": 6}.get(OUTPUT_TYPES[name], 1)
    return (0,) * count if OUTPUT_TYPES[name] in ("VECTOR6INT32", "UINT64", "UINT32", "INT32") else (0.0,) * count


def _session(client: socket.socket, state: Any, served: Any) -> None:
    buffer = b""
    streaming = threading.Event()
    recipe: list[str] = []
    started = time.monotonic()
    lock = threading.Lock()

    def read(n: int) -> bytes:
        nonlocal buffer
        while len(buffer) < n:
            data = client.recv(65536)
            if not data:
                raise ConnectionError("the client hung up")
            buffer += data
        out, buffer = buffer[:n], buffer[n:]
        return out

    def stream() -> None:
        fmt = ">B" + "".join(_FORMATS[OUTPUT_TYPES[name]] for name in recipe)
        while streaming.is_set():
            with state.get_lock():
                snapshot = list(state)
            values = [v for name in recipe for v in _values(name, snapshot, started)]
            try:
                with lock:
                    client.sendall(_packet("U", struct.pack(fmt, 1, *values)))
            except OSError:
                return
            time.sleep(0.002)  # 500 Hz

    try:
        while True:
            size, kind = struct.unpack(">HB", read(3))
            payload = read(size - 3)
            served.value += 1
            reply: bytes | None = None
            if chr(kind) == "V":
                reply = _packet("V", struct.pack(">B", struct.unpack(">H", payload)[0] == 2))
            elif chr(kind) == "v":
                reply = _packet("v", struct.pack(">IIII", 5, 11, 0, 0))
            elif chr(kind) == "O":
                recipe[:] = [name for name in payload[8:].decode().split(",") if name]  # ur-rtde ends it with a comma
                types = ",".join(OUTPUT_TYPES.get(name, "NOT_FOUND") for name in recipe)
                reply = _packet("O", struct.pack(">B", 1) + types.encode())
            elif chr(kind) == "S":
                streaming.set()
                threading.Thread(target=stream, daemon=True).start()
                reply = _packet("S", struct.pack(">B", 1))
            elif chr(kind) == "P":
                streaming.clear()
                reply = _packet("P", struct.pack(">B", 1))
            if reply is not None:
                with lock:
                    client.sendall(reply)
    except (ConnectionError, OSError):
        streaming.clear()
        client.close()


def _serve(port: int, state: Any, served: Any, ready: Any) -> None:
    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", port))
    server.listen(4)
    ready.set()
    while True:
        client, _ = server.accept()
        threading.Thread(target=_session, args=(client, state, served), daemon=True).start()


class RTDEServerFake:
    """The RTDE output side of a UR controller on 127.0.0.1 (ur-rtde's receive interface has no port option:
    30004), in a child process; :meth:`publish` sets the state it streams."""

    def __init__(self, port: int = 30004) -> None:
        context = multiprocessing.get_context("spawn")
        self._state = context.Array("d", _STATE)
        self._served = context.Value("i", 0)
        ready = context.Event()
        self._process = context.Process(
            target=_serve, args=(port, self._state, self._served, ready), daemon=True, name="rtde-fake"
        )
        self._process.start()
        if not ready.wait(20):
            self.close()
            raise RuntimeError(f"the RTDE fake did not start listening on 127.0.0.1:{port}")
        self.publish([0.0] * 6, [0.0] * 6)

    @property
    def packets_served(self) -> int:
        """RTDE requests the fake has answered (the client spoke the protocol)."""
        return int(self._served.value)

    def publish(
        self, q: Sequence[float], tcp: Sequence[float], safety_bits: int = 0, safety_mode: int = SAFETY_NORMAL
    ) -> None:
        with self._state.get_lock():
            self._state[:] = [*map(float, q), *map(float, tcp), float(safety_bits), float(safety_mode)]

    def close(self) -> None:
        """Stop the controller: its connections drop, as when the cable is pulled."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join(5)

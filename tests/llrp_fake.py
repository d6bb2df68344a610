"""A fake LLRP reader on 127.0.0.1: LLRP 1.0.1 binary messages, packed here by hand from the spec.

It answers what :class:`rfgrasp_bt.hw.llrp.LLRPReader` sends (each request's ``*_RESPONSE`` with an
``LLRPStatus`` of success; Impinj's custom ``IMPINJ_ENABLE_EXTENSIONS_RESPONSE``) and, while its
ROSpec runs, sends ``RO_ACCESS_REPORT`` messages whose ``TagReportData`` carry EPC-96, AntennaID,
PeakRSSI, ChannelIndex and Impinj's RFPhaseAngle and PeakRSSI custom parameters. The reads come
from ``reads()``: a list of (epc hex, antenna, channel, phase rad, rssi dBm). Packing the bytes here,
independently of sllurp (which the client uses to decode), tests the client against the wire format.
"""

from __future__ import annotations

import abc
import contextlib
import math
import socket
import struct
import threading
from collections.abc import Callable

_HEADER = struct.Struct("!HII")
_VERSION = 1
IMPINJ = 25882
TYPE_CUSTOM = 1023
RESPONSES = {20: 30, 21: 31, 22: 32, 23: 33, 24: 34, 14: 4}  # ADD, DELETE, START, STOP, ENABLE ROSPEC; CLOSE
Read = tuple[str, int, int, float, float]


def message(msg_type: int, msg_id: int, body: bytes) -> bytes:
    return _HEADER.pack((_VERSION << 10) | msg_type, _HEADER.size + len(body), msg_id) + body


def tlv(param_type: int, body: bytes) -> bytes:
    return struct.pack("!HH", param_type, 4 + len(body)) + body


def status_ok() -> bytes:
    return tlv(287, struct.pack("!HH", 0, 0))  # LLRPStatus: StatusCode M_Success, empty ErrorDescription


def custom_param(subtype: int, body: bytes) -> bytes:
    return tlv(TYPE_CUSTOM, struct.pack("!II", IMPINJ, subtype) + body)


def tag_report(epc: str, antenna: int, channel: int, phase: float, rssi: float) -> bytes:
    body = b"".join(
        [
            bytes([0x80 | 13]) + bytes.fromhex(epc),  # EPC-96 (TV)
            bytes([0x80 | 1]) + struct.pack("!H", antenna),  # AntennaID
            bytes([0x80 | 6]) + struct.pack("!b", max(-128, min(127, round(rssi)))),  # PeakRSSI
            bytes([0x80 | 7]) + struct.pack("!H", channel),  # ChannelIndex
            custom_param(56, struct.pack("!H", round(phase / (2 * math.pi) * 4096) % 4096)),  # ImpinjRFPhaseAngle
            custom_param(57, struct.pack("!h", round(rssi * 100))),  # ImpinjPeakRSSI
        ]
    )
    return tlv(240, body)


class LoopbackServer(abc.ABC):
    """A TCP server on 127.0.0.1 (a free port) running ``_session(client)`` for each client, one thread each."""

    def __init__(self) -> None:
        self._server = socket.create_server(("127.0.0.1", 0))
        self.port = self._server.getsockname()[1]
        self._client: socket.socket | None = None
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                client, _ = self._server.accept()
            except OSError:
                return
            self._client = client
            threading.Thread(target=self._guarded, args=(client,), daemon=True).start()

    def _guarded(self, client: socket.socket) -> None:
        with client, contextlib.suppress(OSError):  # OSError: the client went away
            self._session(client)

    @abc.abstractmethod
    def _session(self, client: socket.socket) -> None:
        """What the server does with one client's connection (the protocol the fake speaks)."""

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self._server.shutdown(socket.SHUT_RDWR)  # wakes the thread blocked in accept()
        self._server.close()


class FakeLLRPReader(LoopbackServer):
    """Serves LLRP; ``stop_answering`` makes it go silent, ``drop`` closes the client's socket."""

    def __init__(self, reads: Callable[[], list[Read]], per_report: int = 20) -> None:
        self.reads = reads
        self.per_report = per_report
        self.received: list[int] = []
        self.stop_answering = False
        #: ConnectionAttemptEvent status sent on connect: 0 success, 1..4 LLRP's failure reasons
        self.connection_status = 0
        super().__init__()

    def _recv_exact(self, client: socket.socket, n: int) -> bytes:
        data = b""
        while len(data) < n:
            chunk = client.recv(n - len(data))
            if not chunk:
                raise OSError("client closed")
            data += chunk
        return data

    def _session(self, client: socket.socket) -> None:
        event = tlv(246, tlv(128, struct.pack("!Q", 0)) + tlv(256, struct.pack("!H", self.connection_status)))
        client.sendall(message(63, 0, event))
        while True:
            header = self._recv_exact(client, _HEADER.size)
            type_field, length, msg_id = _HEADER.unpack(header)
            body = self._recv_exact(client, length - _HEADER.size)
            msg_type = type_field & 0x3FF
            self.received.append(msg_type)
            if self.stop_answering:
                continue
            if msg_type == TYPE_CUSTOM:  # IMPINJ_ENABLE_EXTENSIONS (subtype 21) -> its response (22)
                vendor, subtype = struct.unpack_from("!IB", body)
                assert (vendor, subtype) == (IMPINJ, 21)
                client.sendall(message(TYPE_CUSTOM, msg_id, struct.pack("!IB", IMPINJ, 22) + status_ok()))
                continue
            client.sendall(message(RESPONSES[msg_type], msg_id, status_ok()))
            if msg_type == 22:  # START_ROSPEC: report this window's reads
                reads = self.reads()
                for i in range(0, len(reads), self.per_report):
                    chunk = b"".join(tag_report(*r) for r in reads[i : i + self.per_report])
                    client.sendall(message(61, 0, chunk))
            if msg_type == 14:
                return

    def drop(self) -> None:
        if self._client is not None:
            self._client.shutdown(socket.SHUT_RDWR)

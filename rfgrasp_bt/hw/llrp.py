"""An LLRP RFID reader client: per-antenna phase, RSSI and channel of every tag read.

LLRP (EPCglobal Low Level Reader Protocol 1.0.1) runs over TCP port 5084 as binary messages. This
client speaks the few a localiser needs: it waits for the reader's ``READER_EVENT_NOTIFICATION``
(connection attempt), sends ``IMPINJ_ENABLE_EXTENSIONS`` (Impinj readers report RF phase only with
it), ``DELETE_ROSPEC`` (all), ``ADD_ROSPEC`` (every cell antenna, reports with antenna id, channel
index, peak RSSI and Impinj's RF phase angle and peak RSSI), ``ENABLE_ROSPEC``, and per read window
``START_ROSPEC`` ... ``STOP_ROSPEC``, collecting ``RO_ACCESS_REPORT`` messages in between;
``CLOSE_CONNECTION`` at the end. Messages are encoded and decoded with sllurp's LLRP codec
(``sllurp.llrp.LLRPMessage``, imported when a reader is opened); the socket, the sequencing and the
timeouts are this module's, so a reader that stops answering is a
:class:`~rfgrasp_bt.interfaces.HardwareFault` within ``timeout`` seconds.
"""

from __future__ import annotations

import contextlib
import math
import socket
import struct
import time
from dataclasses import dataclass
from typing import Any

from rfgrasp_bt.interfaces import HardwareFault

__all__ = ["LLRP_PORT", "TagRead", "LLRPReader"]

LLRP_PORT = 5084
_HEADER = struct.Struct("!HII")  # version|type, length, message id
_ROSPEC_ID = 1
#: Impinj reports the RF phase angle as 0..4095 over one turn, its peak RSSI in centi-dBm.
_PHASE_UNITS = 4096


@dataclass(frozen=True)
class TagRead:
    """One tag singulation as a reader reports it."""

    epc: str
    antenna: int
    channel: int  # the hop table's 1-based channel index
    phase: float  # rad, [0, 2 pi)
    rssi: float  # dBm
    time: float  # s, when the report arrived (monotonic)


def _codec() -> tuple[Any, Any]:
    try:
        from sllurp.llrp import LLRPMessage
        from sllurp.llrp_proto import LLRPROSpec
    except ImportError as exc:
        raise HardwareFault(f"sllurp is not installed ({exc}): pip install 'rfgrasp-bt[hw]'") from exc
    return LLRPMessage, LLRPROSpec


def _epc(value: Any) -> str:
    return value.decode("ascii") if isinstance(value, bytes) else str(value)


def _read(report: dict[str, Any], now: float) -> TagRead | None:
    """A TagRead from one decoded TagReportData; None without phase (not an Impinj-style report)."""
    phase = report.get("ImpinjRFPhaseAngle")
    if phase is None or "AntennaID" not in report or "ChannelIndex" not in report:
        return None
    rssi = report["ImpinjPeakRSSI"] / 100.0 if "ImpinjPeakRSSI" in report else float(report.get("PeakRSSI", -128))
    return TagRead(
        epc=_epc(report.get("EPC", report.get("EPC-96", ""))).lower(),
        antenna=int(report["AntennaID"]),
        channel=int(report["ChannelIndex"]),
        phase=2 * math.pi * (int(phase) % _PHASE_UNITS) / _PHASE_UNITS,
        rssi=float(rssi),
        time=now,
    )


class LLRPReader:
    """A connected LLRP reader with one ROSpec over ``antennas``; :meth:`read` runs one window."""

    def __init__(self, host: str, antennas: tuple[int, ...], port: int = LLRP_PORT, timeout: float = 3.0) -> None:
        self._message, rospec_class = _codec()
        self.where = f"LLRP reader at {host}:{port}"
        self._timeout = timeout
        self._buffer = b""
        self._next_id = 1
        try:
            self._sock = socket.create_connection((host, port), timeout=timeout)
        except OSError as exc:
            raise HardwareFault(f"cannot connect to the {self.where}: {exc}") from exc
        self._sock.settimeout(timeout)
        event = self._expect("READER_EVENT_NOTIFICATION").get("ReaderEventNotificationData", {})
        attempt = event.get("ConnectionAttemptEvent", {}).get("Status", "Success")
        if attempt != "Success":  # another client holds the reader
            self._sock.close()
            raise HardwareFault(f"the {self.where} refused the connection: {attempt}")
        self._request({"IMPINJ_ENABLE_EXTENSIONS": {}}, "IMPINJ_ENABLE_EXTENSIONS_RESPONSE")
        self._request({"DELETE_ROSPEC": {"ROSpecID": 0}}, "DELETE_ROSPEC_RESPONSE")
        rospec = rospec_class(
            None,
            _ROSPEC_ID,
            antennas=tuple(antennas),
            tag_content_selector={"EnableChannelIndex": True, "EnablePeakRSSI": True, "EnableAntennaID": True},
            impinj_tag_content_selector={
                "EnableRFPhaseAngle": True,
                "EnablePeakRSSI": True,
                "EnableRFDopplerFrequency": False,
            },
        )
        self._request({"ADD_ROSPEC": {"ROSpecID": _ROSPEC_ID, "ROSpec": rospec}}, "ADD_ROSPEC_RESPONSE")
        self._request({"ENABLE_ROSPEC": {"ROSpecID": _ROSPEC_ID}}, "ENABLE_ROSPEC_RESPONSE")

    # Messages ----------------------------------------------------------------------------------------

    def _send(self, body: dict[str, Any]) -> None:
        name = next(iter(body))
        body[name].setdefault("ID", self._next_id)
        self._next_id += 1
        try:
            self._sock.sendall(self._message(msgdict=body).msgbytes)
        except OSError as exc:
            raise HardwareFault(f"lost connection to the {self.where}: {exc}") from exc

    def _receive(self, deadline: float) -> dict[str, Any]:
        """The next whole message (decoded), or a HardwareFault once ``deadline`` passes."""
        while True:
            if len(self._buffer) >= _HEADER.size:
                length = _HEADER.unpack_from(self._buffer)[1]
                if length < _HEADER.size or length > 1 << 20:
                    raise HardwareFault(f"the {self.where} sent a malformed message (length {length})")
                if len(self._buffer) >= length:
                    data, self._buffer = self._buffer[:length], self._buffer[length:]
                    return dict(self._message(msgbytes=data).msgdict)
            left = deadline - time.monotonic()
            if left <= 0:
                raise HardwareFault(f"the {self.where} did not answer within {self._timeout:g} s")
            self._sock.settimeout(left)
            try:
                chunk = self._sock.recv(65536)
            except TimeoutError:
                continue
            except OSError as exc:
                raise HardwareFault(f"lost connection to the {self.where}: {exc}") from exc
            if not chunk:
                raise HardwareFault(f"lost connection to the {self.where}")
            self._buffer += chunk

    def _expect(self, name: str, reads: list[TagRead] | None = None) -> dict[str, Any]:
        """Wait for message ``name``; reports that arrive meanwhile go to ``reads``; an error status faults."""
        deadline = time.monotonic() + self._timeout
        while True:
            message = self._receive(deadline)
            got, body = next(iter(message.items()))
            if got == "RO_ACCESS_REPORT" and reads is not None:
                self._collect(body, reads)
            elif got == name:
                status = body.get("LLRPStatus", {}).get("StatusCode", "Success") if isinstance(body, dict) else ""
                if status not in ("Success", 0):
                    error = body["LLRPStatus"].get("ErrorDescription", "")
                    raise HardwareFault(f"the {self.where} answered {name} with {status}: {error}")
                return body
            elif got == "KEEPALIVE":
                self._send({"KEEPALIVE_ACK": {}})

    def _request(self, body: dict[str, Any], response: str, reads: list[TagRead] | None = None) -> None:
        self._send(body)
        self._expect(response, reads)

    def _collect(self, body: dict[str, Any], reads: list[TagRead]) -> None:
        now = time.monotonic()
        for report in body.get("TagReportData", []):
            read = _read(report, now)
            if read is not None:
                reads.append(read)

    # Reading -----------------------------------------------------------------------------------------

    def read(self, window: float) -> list[TagRead]:
        """Inventory for ``window`` seconds on every antenna; every phase-carrying read."""
        reads: list[TagRead] = []
        self._request({"START_ROSPEC": {"ROSpecID": _ROSPEC_ID}}, "START_ROSPEC_RESPONSE", reads)
        end = time.monotonic() + window
        while time.monotonic() < end:
            try:
                message = self._receive(end)
            except HardwareFault as exc:
                if "did not answer" in str(exc):
                    break
                raise
            got, body = next(iter(message.items()))
            if got == "RO_ACCESS_REPORT":
                self._collect(body, reads)
            elif got == "KEEPALIVE":
                self._send({"KEEPALIVE_ACK": {}})
        self._request({"STOP_ROSPEC": {"ROSpecID": _ROSPEC_ID}}, "STOP_ROSPEC_RESPONSE", reads)
        return reads

    def close(self) -> None:
        try:
            with contextlib.suppress(HardwareFault):  # a reader that went away is closed all the same
                self._request({"CLOSE_CONNECTION": {}}, "CLOSE_CONNECTION_RESPONSE")
        finally:
            self._sock.close()

"""One logger object that every part of rfgrasp-bt logs to rerun through.

Scene, perception, planning, grasping and the tree view all call :meth:`RerunLogger.log` with rerun
archetypes under their own entity paths (``world/...``, ``perception/...``, ``plan/...``,
``grasp/...``, ``tree/...``). With no sink configured the logger is disabled and every call is a
no-op, so callers never test for it; when disabled, expensive payloads can be skipped by checking
:attr:`RerunLogger.enabled` first.

Time: two timelines, ``tick`` (sequence) and ``sim_time`` (duration, seconds), set by the runtime
once per tick through :meth:`RerunLogger.set_time`.

``rerun`` is imported only when a recording is made (it costs about a second at start-up, and
``rfgrasp validate`` never records).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import rerun as rr
    import rerun.blueprint as rrb

__all__ = ["RerunLogger", "NULL_LOGGER", "DEFAULT_VIEWER_URL", "VIEWER_SCHEMES"]

APP_ID = "rfgrasp_bt"
#: URL schemes of a running viewer's gRPC endpoint (rerun 0.41's ``connect_grpc``)
VIEWER_SCHEMES = ("rerun://", "rerun+http://", "rerun+https://")
DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"


class RerunLogger:
    """A thin wrapper over one explicit :class:`rerun.RecordingStream`."""

    def __init__(self, recording: rr.RecordingStream | None = None) -> None:
        self._rec = recording
        self.set_time(0, 0.0)  # what a world logs while it is built lands on tick 0, not on log_time only

    # Construction -------------------------------------------------------------------------------

    @classmethod
    def disabled(cls) -> RerunLogger:
        return cls(None)

    @classmethod
    def to_file(cls, path: str | Path, blueprint: rrb.Blueprint | None = None) -> RerunLogger:
        """Record to an ``.rrd`` file (parent folders are created)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        rec = _recording_stream()
        rec.save(str(path), default_blueprint=blueprint)
        return cls(rec)

    @classmethod
    def spawn(cls, blueprint: rrb.Blueprint | None = None) -> RerunLogger:
        """Open (or connect to) a rerun viewer."""
        rec = _recording_stream()
        rec.spawn(default_blueprint=blueprint)
        return cls(rec)

    @classmethod
    def connect(cls, url: str = DEFAULT_VIEWER_URL, blueprint: rrb.Blueprint | None = None) -> RerunLogger:
        """Stream to a viewer that is already running (``rerun`` listens on port 9876 by default)."""
        rec = _recording_stream()
        rec.connect_grpc(url, default_blueprint=blueprint)
        return cls(rec)

    @classmethod
    def in_memory(cls) -> tuple[RerunLogger, Any]:
        """A logger plus its memory sink (``sink.drain_as_bytes()``), for tests."""
        rec = _recording_stream()
        sink = rec.memory_recording()
        return cls(rec), sink

    @classmethod
    def from_option(cls, option: str | None, blueprint: rrb.Blueprint | None = None) -> RerunLogger:
        """The CLI's ``--rerun`` value: None (off), ``spawn``, ``connect``, a viewer URL, or a file path.

        ``spawn`` starts a viewer (or uses the one on port 9876); ``connect`` streams to a running
        viewer at :data:`DEFAULT_VIEWER_URL`; ``rerun+http://host:port/proxy`` to that one. Any other
        ``scheme://`` raises ValueError naming the valid forms.
        """
        if not option:
            return cls.disabled()
        if option == "spawn":
            return cls.spawn(blueprint)
        if option == "connect":
            return cls.connect(DEFAULT_VIEWER_URL, blueprint)
        if option.startswith(VIEWER_SCHEMES):
            return cls.connect(option, blueprint)
        if "://" in option:
            urls = ", ".join(f"{scheme}HOST:PORT/proxy" for scheme in VIEWER_SCHEMES)
            raise ValueError(f"'{option}' is not a rerun viewer URL: use {urls}, 'connect', 'spawn' or a FILE.rrd")
        return cls.to_file(option, blueprint)

    @staticmethod
    def is_live(option: str | None) -> bool:
        """Whether a ``--rerun`` value streams to a viewer rather than writing a file."""
        return bool(option) and (option in ("spawn", "connect") or "://" in option)

    # Use ----------------------------------------------------------------------------------------

    @property
    def enabled(self) -> bool:
        return self._rec is not None

    @property
    def recording(self) -> rr.RecordingStream | None:
        return self._rec

    def set_time(self, tick: int, sim_time: float) -> None:
        self.tick = tick
        self.sim_time = sim_time
        if self._rec is not None:
            self._rec.set_time("tick", sequence=tick)
            self._rec.set_time("sim_time", duration=sim_time)

    def log(self, entity_path: str, *archetypes: Any, static: bool = False) -> None:
        if self._rec is not None:
            self._rec.log(entity_path, *archetypes, static=static)

    def send_blueprint(self, blueprint: rrb.Blueprint) -> None:
        if self._rec is not None:
            self._rec.send_blueprint(blueprint)

    def close(self) -> None:
        """Flush and close the sink; safe to call twice."""
        if self._rec is not None:
            self._rec.flush()
            self._rec.disconnect()
            self._rec = None


def _recording_stream() -> rr.RecordingStream:
    import rerun as rr

    return rr.RecordingStream(APP_ID)


NULL_LOGGER = RerunLogger.disabled()

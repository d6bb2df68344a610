"""The cell file: how a real work cell is wired (addresses, calibration, limits), checked like a tree.

A cell file is YAML (``docs/hardware.md`` describes every key; ``docs/cells/example.yaml`` is one).
:func:`load_cell` reads it with :mod:`rfgrasp_bt.yamlpos` (safe loading, size and alias bounds) and
reports every problem at once as ``path:line:col: what is wrong``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.errors import InputError, Problem
from rfgrasp_bt.interfaces import Place
from rfgrasp_bt.sim.scenario import _Checker
from rfgrasp_bt.yamlpos import load

__all__ = ["GRIPPERS", "CellConfig", "RobotCell", "CameraCell", "AntennaCell", "RFIDCell", "load_cell", "parse_cell"]

GRIPPERS = ("robotiq_socket", "tool_io")
_TOP = {"name", "control_period", "robot", "camera", "rfid", "workspace", "places"}
_ROBOT = {"host", "base_pose", "tcp", "joint_speed", "joint_acceleration", "tool_speed", "tool_acceleration", "gripper"}
_GRIPPER = {"type", "port", "digital_out"}
_CAMERA = {"serial", "width", "height", "fps", "hand_eye"}
_RFID = {
    "host", "port", "antennas", "channel_mhz", "read_window", "min_rssi_dbm", "phase_noise", "range_floor", "tags",
}  # fmt: skip
_POSE = {"position", "rpy_deg"}


@dataclass(frozen=True)
class RobotCell:
    host: str
    base_pose: np.ndarray  # (4, 4) robot base in the world (table) frame
    tcp: tuple[float, ...]  # flange to TCP as UR's [x, y, z, rx, ry, rz] (metres, axis-angle)
    joint_speed: float  # rad/s, leading axis
    joint_acceleration: float  # rad/s^2
    tool_speed: float  # m/s
    tool_acceleration: float  # m/s^2
    gripper: str = "robotiq_socket"
    gripper_port: int = 63352
    gripper_digital_out: int = 0


@dataclass(frozen=True)
class CameraCell:
    serial: str | None
    width: int
    height: int
    fps: int
    hand_eye: np.ndarray  # (4, 4) flange to camera optical frame (OpenCV axes)


@dataclass(frozen=True)
class AntennaCell:
    id: int
    position: np.ndarray  # (3,) world frame
    range_offset: float  # m, cable and reader delay as extra one-way path (calibrated)


@dataclass(frozen=True)
class RFIDCell:
    host: str
    port: int
    antennas: tuple[AntennaCell, ...]
    channel_first_mhz: float
    channel_step_mhz: float
    read_window: float  # s, one localisation's inventory window
    min_rssi_dbm: float
    phase_noise: float  # rad, per read (weights the ranges)
    range_floor: float  # m, per-antenna range error that more reads do not average out (multipath, calibration)
    tags: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class CellConfig:
    name: str
    source: str
    control_period: float
    robot: RobotCell
    camera: CameraCell
    rfid: RFIDCell
    workspace_low: np.ndarray
    workspace_high: np.ndarray
    places: dict[str, Place]

    def in_workspace(self, point: np.ndarray) -> bool:
        return bool(np.all(point >= self.workspace_low) and np.all(point <= self.workspace_high))


def _pose(c: _Checker, parent: dict, key: str, what: str, default: np.ndarray) -> np.ndarray:
    m = c.mapping(parent, key, f"{what}.{key}", _POSE)
    if not m:
        return default
    position = c.vector(m, "position", (3,), f"{what}.{key}", (0.0, 0.0, 0.0))
    rpy = c.vector(m, "rpy_deg", (3,), f"{what}.{key}", (0.0, 0.0, 0.0))
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy or (0, 0, 0), degrees=True).as_matrix()
    T[:3, 3] = position or (0, 0, 0)
    return T


def _host(c: _Checker, m: dict | None, what: str) -> str:
    if m is None:  # the section itself is wrong, already reported
        return "invalid"
    host = c.string(m, "host", None, what) or "invalid"
    if any(ch.isspace() for ch in host):
        c.error(m, "host", f"{what}.host must be a host name or IP address, got {host!r}")
    return host


def _robot(c: _Checker, doc: dict) -> RobotCell:
    section = c.mapping(doc, "robot", "robot", _ROBOT)
    m = section or {}
    if "robot" not in doc:
        c.error(doc, "robot", "missing required 'robot'")
    g = c.mapping(m, "gripper", "robot.gripper", _GRIPPER) or {}
    tcp = c.vector(m, "tcp", (6,), "robot", (0.0, 0.0, 0.150, 0.0, 0.0, 0.0))
    return RobotCell(
        host=_host(c, section if "robot" in doc else None, "robot"),
        base_pose=_pose(c, m, "base_pose", "robot", WORKSPACE.base_pose()),
        tcp=tcp or (0.0, 0.0, 0.150, 0.0, 0.0, 0.0),
        # UR e-series limits: 180 deg/s per joint, 1 m/s at the tool; the defaults are the simulator's
        joint_speed=c.number(m, "joint_speed", 0.5, "robot", 0.01, math.pi) or 0.5,
        joint_acceleration=c.number(m, "joint_acceleration", 1.0, "robot", 0.01, 10.0) or 1.0,
        tool_speed=c.number(m, "tool_speed", 0.15, "robot", 0.001, 1.0) or 0.15,
        tool_acceleration=c.number(m, "tool_acceleration", 0.5, "robot", 0.01, 5.0) or 0.5,
        gripper=c.string(g, "type", "robotiq_socket", "robot.gripper", GRIPPERS) or "robotiq_socket",
        gripper_port=c.integer(g, "port", 63352, "robot.gripper", 1, 65535),
        gripper_digital_out=c.integer(g, "digital_out", 0, "robot.gripper", 0, 1),
    )


def _camera(c: _Checker, doc: dict) -> CameraCell:
    m = c.mapping(doc, "camera", "camera", _CAMERA) or {}
    serial = m.get("serial")
    if serial is not None and not isinstance(serial, str | int):
        c.error(m, "serial", f"camera.serial must be the device's serial number, got {serial!r}")
        serial = None
    from rfgrasp_bt.kinematics import UR5E

    return CameraCell(
        serial=None if serial is None else str(serial),
        width=c.integer(m, "width", 640, "camera", 16, 1920),
        height=c.integer(m, "height", 480, "camera", 16, 1080),
        fps=c.integer(m, "fps", 30, "camera", 6, 90),
        hand_eye=_pose(c, m, "hand_eye", "camera", UR5E.flange_to_camera),
    )


def _is_hex(text: str) -> bool:
    return all(ch in "0123456789abcdefABCDEF" for ch in text)


def _rfid(c: _Checker, doc: dict) -> RFIDCell:
    section = c.mapping(doc, "rfid", "rfid", _RFID)
    m = section or {}
    if "rfid" not in doc:
        c.error(doc, "rfid", "missing required 'rfid'")
    antennas: list[AntennaCell] = []
    for i, a in enumerate(c.items(m, "antennas")):
        c.unknown_keys(a, {"id", "position", "range_offset"}, f"rfid.antennas[{i}]")
        antennas.append(
            AntennaCell(
                id=c.integer(a, "id", i + 1, f"rfid.antennas[{i}]", 1, 65535),
                position=np.asarray(c.vector(a, "position", (3,), f"rfid.antennas[{i}]") or (0, 0, 0), float),
                range_offset=c.number(a, "range_offset", 0.0, f"rfid.antennas[{i}]", -50.0, 50.0) or 0.0,
            )
        )
    if "antennas" in m and len(antennas) < 4:
        c.error(m, "antennas", "rfid.antennas: a 3D position needs at least 4 antennas")
    if len({a.id for a in antennas}) != len(antennas):
        c.error(m, "antennas", "rfid.antennas: antenna ids must be distinct")
    ch = c.mapping(m, "channel_mhz", "rfid.channel_mhz", {"first", "step"}) or {}
    tags = m.get("tags", {})
    if not isinstance(tags, dict) or any(not isinstance(v, dict | type(None)) for v in tags.values()):
        c.error(m, "tags", "rfid.tags must map each tag's name to a mapping of attributes")
        tags = {}
    for name, attributes in tags.items():
        epc = (attributes or {}).get("epc")
        if epc is not None and not (isinstance(epc, str) and len(epc) == 24 and _is_hex(epc)):
            c.error(attributes, "epc", f"rfid.tags.{name}.epc must be an EPC-96 as 24 hex digits, got {epc!r}")
    return RFIDCell(
        host=_host(c, section if "rfid" in doc else None, "rfid"),
        port=c.integer(m, "port", 5084, "rfid", 1, 65535),
        antennas=tuple(antennas),
        channel_first_mhz=c.number(ch, "first", 902.75, "rfid.channel_mhz", 800.0, 1000.0) or 902.75,
        channel_step_mhz=c.number(ch, "step", 0.5, "rfid.channel_mhz", 0.01, 10.0) or 0.5,
        read_window=c.number(m, "read_window", 0.5, "rfid", 0.05, 10.0) or 0.5,
        min_rssi_dbm=c.number(m, "min_rssi_dbm", -85.0, "rfid", -120.0, 0.0) or -85.0,
        phase_noise=c.number(m, "phase_noise", 0.1, "rfid", 1e-4, 1.5) or 0.1,
        range_floor=c.number(m, "range_floor", 0.01, "rfid", 0.0, 1.0) or 0.0,
        tags={str(epc): dict(v or {}) for epc, v in tags.items()},
    )


def parse_cell(doc: Any, source: str = "<cell>") -> CellConfig:
    """Validate a parsed cell document; one :class:`InputError` lists every problem."""
    if not isinstance(doc, dict):
        raise InputError(Problem(source, 1, 1, "a cell file must be a YAML mapping"))
    c = _Checker(source)
    c.unknown_keys(doc, _TOP, "the cell")
    robot, camera, rfid = _robot(c, doc), _camera(c, doc), _rfid(c, doc)
    ws = c.mapping(doc, "workspace", "workspace", {"low", "high"}) or {}
    low = c.vector(ws, "low", (3,), "workspace", (-0.45, -0.65, 0.0))
    high = c.vector(ws, "high", (3,), "workspace", (0.45, 0.65, 0.75))
    if low and high and any(lo >= hi for lo, hi in zip(low, high, strict=True)):
        c.error(ws, "high", "workspace.high must exceed workspace.low on every axis")
    places: dict[str, Place] = {}
    raw_places = c.mapping(doc, "places", "places", set(doc.get("places") or {})) or {}
    for name, p in raw_places.items():
        if not isinstance(p, dict):
            c.error(raw_places, name, f"places.{name} must be a mapping with center and half_extents")
            continue
        c.unknown_keys(p, {"center", "half_extents"}, f"places.{name}")
        center = c.vector(p, "center", (3,), f"places.{name}")
        half = c.vector(p, "half_extents", (3,), f"places.{name}", positive=True)
        if center and half:
            places[str(name)] = Place(str(name), np.asarray(center, float), np.asarray(half, float))
    period = c.number(doc, "control_period", 0.05, "the cell", 0.002, 0.5) or 0.05
    if c.problems:
        raise InputError(c.problems)
    return CellConfig(
        name=str(doc.get("name", Path(source).stem)),
        source=source,
        control_period=period,
        robot=robot,
        camera=camera,
        rfid=rfid,
        workspace_low=np.asarray(low, float),
        workspace_high=np.asarray(high, float),
        places=places,
    )


def load_cell(path: str | Path) -> CellConfig:
    return parse_cell(load(path), str(path))

"""Fakes of the cell's devices, backed by the simulator, for the hardware adapters' tests.

- :class:`FakeRTDE`: ur-rtde's ``RTDEControlInterface`` and ``RTDEReceiveInterface`` (the method names,
  arguments and return conventions ur-rtde documents: ``moveJ(q, speed, acceleration, asynchronous)``
  returns a bool, ``getAsyncOperationProgress()`` is negative once an asynchronous move has ended,
  poses are ``[x, y, z, rx, ry, rz]`` in the base frame with the controller's TCP) over a
  :class:`~rfgrasp_bt.sim.robot.SimRobot`. It is a fake of the Python interface, not of the RTDE wire
  protocol (port 30004).
- :class:`LineServer`: a loopback TCP server of text lines: the UR dashboard (29999) and the Robotiq
  URCap socket (63352) fakes answer through it.
- :class:`SimFrames`: librealsense's ``rs.software_device`` with a depth (z16) and a colour (rgb8)
  sensor, fed with the simulator's wrist-camera frames; ``wait_for_frames`` returns real
  pyrealsense2 framesets from an ``rs.syncer``.
- :func:`fake_cell_world`: a :class:`~rfgrasp_bt.hw.world.CellWorld` over all of them, the LLRP
  reader fake of ``llrp_fake.py`` reporting phases synthesised from the simulator's tags, whose
  ``step`` also steps the simulator (lock-step, so runs are repeatable).
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from llrp_fake import FakeLLRPReader, LoopbackServer
from rf_reads import synthesise_reads

from rfgrasp_bt.hw.cell import CellConfig, parse_cell
from rfgrasp_bt.hw.grippers import RobotiqSocketGripper
from rfgrasp_bt.hw.llrp import LLRPReader
from rfgrasp_bt.hw.realsense import RealSenseCamera
from rfgrasp_bt.hw.rfid import LLRPRFIDReader
from rfgrasp_bt.hw.ur import URArm, pose_to_ur, ur_to_pose
from rfgrasp_bt.hw.world import CellWorld
from rfgrasp_bt.kinematics import GRIPPER, UR5E
from rfgrasp_bt.viz.logger import NULL_LOGGER

TCP = (0.0, 0.0, 0.150, 0.0, 0.0, 0.0)


class FakeRTDE:
    """ur-rtde's control and receive interfaces over a simulated arm; ``calls`` records every call."""

    def __init__(self, robot: Any) -> None:
        self.sim = robot
        self.calls: list[tuple[str, tuple[Any, ...]]] = []
        self.connected = True
        self.protective_stop = False
        self.tcp = np.eye(4)
        self.control = _Interface(self, _CONTROL)
        self.receive = _Interface(self, _RECEIVE)

    def _base_to_world(self, vector: list[float]) -> np.ndarray:
        """A controller TCP target (base frame) as the world pose of the project's tool frame."""
        flange = ur_to_pose(vector) @ np.linalg.inv(self.tcp)
        return self.sim.base_pose @ flange @ UR5E.flange_to_tool

    def _check(self) -> None:
        if not self.connected:
            raise RuntimeError("RTDE: the connection to the controller is lost")

    # RTDEControlInterface
    def setTcp(self, tcp: list[float]) -> bool:  # noqa: N802 - ur-rtde's names
        self.tcp = ur_to_pose(tcp)
        return True

    def moveJ(self, q: list[float], speed: float = 1.05, acceleration: float = 1.4, asynchronous: bool = False) -> bool:  # noqa: N802
        if self.protective_stop:
            return False
        self.sim.command_joints(np.asarray(q))
        return True

    def moveL(
        self, pose: list[float], speed: float = 0.25, acceleration: float = 1.2, asynchronous: bool = False
    ) -> bool:  # noqa: N802
        if self.protective_stop:
            return False
        return bool(self.sim.command_tool_pose(self._base_to_world(pose), linear=True))

    def stopJ(self, a: float = 2.0, asynchronous: bool = False) -> None:  # noqa: N802
        self.sim.stop()

    def stopL(self, a: float = 10.0, asynchronous: bool = False) -> None:  # noqa: N802
        self.sim.stop()

    def getAsyncOperationProgress(self) -> int:  # noqa: N802
        return -1 if self.sim.motion_done() else 0

    def getInverseKinematicsHasSolution(self, x: list[float], qnear: list[float] = ()) -> bool:  # noqa: N802
        return self.sim.solve_ik(self._base_to_world(x), np.asarray(qnear) if len(qnear) else None) is not None

    def getInverseKinematics(self, x: list[float], qnear: list[float] = ()) -> list[float]:  # noqa: N802
        q = self.sim.solve_ik(self._base_to_world(x), np.asarray(qnear) if len(qnear) else None)
        if q is None:
            raise RuntimeError("getInverseKinematics: no solution")
        return [float(v) for v in q]

    def isConnected(self) -> bool:  # noqa: N802
        return self.connected

    def disconnect(self) -> None:
        self.connected = False

    # RTDEReceiveInterface
    def getActualQ(self) -> list[float]:  # noqa: N802
        self._check()
        return [float(v) for v in self.sim.joint_positions()]

    def getActualTCPPose(self) -> list[float]:  # noqa: N802
        self._check()
        flange_in_base = np.linalg.inv(self.sim.base_pose) @ self.sim.flange_pose()
        return pose_to_ur(flange_in_base @ self.tcp)

    def isProtectiveStopped(self) -> bool:  # noqa: N802
        return self.protective_stop

    def isEmergencyStopped(self) -> bool:  # noqa: N802
        return False

    def getSafetyMode(self) -> int:  # noqa: N802
        return 3 if self.protective_stop else 1  # ur-rtde: 1 NORMAL, 3 PROTECTIVE_STOP


_CONTROL = {
    "setTcp", "moveJ", "moveL", "stopJ", "stopL", "getAsyncOperationProgress", "getInverseKinematics",
    "getInverseKinematicsHasSolution", "isConnected", "disconnect",
}  # fmt: skip
_RECEIVE = {
    "getActualQ", "getActualTCPPose", "isProtectiveStopped", "isEmergencyStopped", "getSafetyMode", "isConnected",
    "disconnect",
}  # fmt: skip


class _Interface:
    """One of the two ur-rtde objects: only its own methods, each call recorded."""

    def __init__(self, fake: FakeRTDE, methods: set[str]) -> None:
        self._fake, self._methods = fake, methods

    def __getattr__(self, name: str) -> Callable[..., Any]:
        if name not in self._methods:
            raise AttributeError(f"this ur-rtde interface has no method {name}")
        method = getattr(self._fake, name)

        def call(*args: Any) -> Any:
            self._fake.calls.append((name, args))
            return method(*args)

        return call


class LineServer(LoopbackServer):
    """A loopback TCP server answering each text line with ``answer(line)`` (None: stay silent)."""

    def __init__(self, answer: Callable[[str], str | None], greeting: str | None = None) -> None:
        self.answer, self.greeting = answer, greeting
        self.lines: list[str] = []
        super().__init__()

    def _session(self, client: socket.socket) -> None:
        with client.makefile("rwb") as stream:
            if self.greeting is not None:
                stream.write(self.greeting.encode() + b"\n")
                stream.flush()
            for raw in stream:
                line = raw.decode().strip()
                self.lines.append(line)
                reply = self.answer(line)
                if reply is not None:
                    stream.write(reply.encode() + b"\n")
                    stream.flush()


def robotiq_server(robot: Any) -> LineServer:
    """The Robotiq URCap socket over a simulated gripper (0 open .. 255 closed)."""
    stroke = GRIPPER.stroke

    def answer(line: str) -> str:
        parts = line.split()
        if parts[:2] == ["SET", "POS"]:
            robot.command_gripper(stroke * (1 - int(parts[2]) / 255))
            return "ack"
        if parts[0] == "SET":
            return "ack"
        if parts == ["GET", "POS"]:
            # The register saturates: jaws a wall holds wider than the stroke read fully open, as on the device.
            return f"POS {min(255, max(0, round(255 * (1 - robot.gripper_opening() / stroke))))}"
        if parts == ["GET", "OBJ"]:
            return "OBJ 3" if robot.gripper_settled() else "OBJ 0"
        return "?"

    return LineServer(answer)


def dashboard_server(state: dict[str, str]) -> LineServer:
    """The UR dashboard server: ``state`` holds robotmode, safetystatus and remote."""

    def answer(line: str) -> str:
        if line == "robotmode":
            return f"Robotmode: {state['robotmode']}"
        if line == "safetystatus":
            return f"Safetystatus: {state['safetystatus']}"
        if line == "is in remote control":
            return state["remote"]
        if line == "unlock protective stop":
            state["safetystatus"] = "NORMAL"
            return "Protective stop releasing"
        if line == "close safety popup":
            return "closing safety popup"
        return f"could not understand: '{line}'"

    return LineServer(answer, greeting="Connected: Universal Robots Dashboard Server")


class SimFrames:
    """A software RealSense: each ``wait_for_frames`` renders the simulated wrist camera into it."""

    def __init__(self, camera: Any) -> None:
        import pyrealsense2 as rs

        self._rs, self._camera = rs, camera
        K = camera.intrinsics
        frame = camera.capture()
        self.width, self.height = frame.width, frame.height
        intrinsics = rs.intrinsics()
        intrinsics.width, intrinsics.height = self.width, self.height
        intrinsics.fx, intrinsics.fy, intrinsics.ppx, intrinsics.ppy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
        intrinsics.model, intrinsics.coeffs = rs.distortion.none, [0.0] * 5
        self.device = rs.software_device()
        self._depth_sensor, self._color_sensor = self.device.add_sensor("Depth"), self.device.add_sensor("Color")
        self._depth_profile = self._stream(self._depth_sensor, rs.stream.depth, 0, 2, rs.format.z16, intrinsics)
        self._color_profile = self._stream(self._color_sensor, rs.stream.color, 1, 3, rs.format.rgb8, intrinsics)
        self._depth_sensor.add_read_only_option(rs.option.depth_units, 0.001)
        identity = rs.extrinsics()
        identity.rotation, identity.translation = [1, 0, 0, 0, 1, 0, 0, 0, 1], [0, 0, 0]
        self._depth_profile.register_extrinsics_to(self._color_profile, identity)
        self.device.create_matcher(rs.matchers.default)
        self._syncer = rs.syncer()
        for sensor, profile in ((self._depth_sensor, self._depth_profile), (self._color_sensor, self._color_profile)):
            sensor.open(profile)
            sensor.start(self._syncer)
        self._number = 0
        self.silent = False

    def _stream(self, sensor: Any, kind: Any, uid: int, bpp: int, fmt: Any, intrinsics: Any) -> Any:
        stream = self._rs.video_stream()
        stream.type, stream.index, stream.uid = kind, 0, uid
        stream.width, stream.height, stream.fps, stream.bpp, stream.fmt = self.width, self.height, 30, bpp, fmt
        stream.intrinsics = intrinsics
        return sensor.add_video_stream(stream)

    def _push(self, sensor: Any, profile: Any, pixels: np.ndarray, bpp: int) -> None:
        frame = self._rs.software_video_frame()
        frame.pixels, frame.bpp, frame.stride = pixels, bpp, self.width * bpp
        frame.timestamp, frame.frame_number = self._number * 33.3, self._number
        frame.domain = self._rs.timestamp_domain.hardware_clock
        frame.profile = profile.as_video_stream_profile()
        sensor.on_video_frame(frame)

    def wait_for_frames(self, timeout_ms: int = 1000) -> Any:
        """Render, push a depth and a colour frame, and hand out the syncer's matched pair.

        The syncer sometimes lets one frame of a pair out alone (a pipeline would not); then the pair
        is pushed again under the next frame number, at most three times.
        """
        if self.silent:
            return self._syncer.wait_for_frames(timeout_ms)  # nothing pushed: librealsense's timeout
        frame = self._camera.capture()
        depth = np.ascontiguousarray(np.round(frame.depth * 1000).astype(np.uint16))
        for _ in range(3):
            self._number += 1
            self._push(self._depth_sensor, self._depth_profile, depth, 2)
            self._push(self._color_sensor, self._color_profile, np.ascontiguousarray(frame.rgb), 3)
            while True:
                ok, frameset = self._syncer.try_wait_for_frames(timeout_ms)
                if not ok:
                    break
                if frameset.size() == 2:
                    return frameset
        raise RuntimeError("Frame did not arrive in time!")

    def stop(self) -> None:
        for sensor in (self._depth_sensor, self._color_sensor):
            sensor.stop()
            sensor.close()


def tag_epc(name: str) -> str:
    """The EPC-96 (hex) the fake reader reports for a scenario's tag name."""
    return name.encode().hex()[:24].ljust(24, "0")


def sim_cell(world: Any, llrp_port: int = 5084, read_window: float = 0.05) -> CellConfig:
    """A cell file's contents matching the simulated cell (antennas, places, tags)."""
    places = {
        n: {"center": p.center.tolist(), "half_extents": p.half_extents.tolist()} for n, p in world.places().items()
    }
    tags = {epc: {**attributes, "epc": tag_epc(epc)} for epc, attributes in world.rfid._tags.items()}
    doc = {
        "name": "fake",
        "control_period": world.control_period,
        "robot": {"host": "127.0.0.1", "tcp": list(TCP), "gripper": {"type": "robotiq_socket"}},
        "camera": {"serial": "sim"},
        "rfid": {
            "host": "127.0.0.1",
            "port": llrp_port,
            "antennas": [{"id": i + 1, "position": list(a)} for i, a in enumerate(world.rfid.antennas)],
            "read_window": read_window,
            "phase_noise": 0.02,
            "range_floor": world.rfid.model.range_noise,
            "tags": tags,
        },
        "workspace": {"low": [-0.6, -0.8, -0.35], "high": [0.6, 0.8, 0.9]},
        "places": places,
    }
    return parse_cell(doc, "<fake cell>")


class FakeCellWorld(CellWorld):
    """The cell world over the fakes; ``step`` steps the simulator too (lock-step)."""

    def __init__(self, sim: Any, cell: CellConfig, fakes: dict[str, Any], **parts: Any) -> None:
        super().__init__(cell, clock=lambda: sim.sim_time, **parts)
        self.sim, self.fakes = sim, fakes

    def step(self) -> None:
        self.sim.step()
        super().step()

    def close(self) -> None:
        try:
            super().close()
        finally:
            for fake in self.fakes.values():
                if hasattr(fake, "close"):
                    fake.close()
            self.sim.close()


SERVO_TREE = (
    "tree: servo\nparameters:\n  target: {type: str, default: E200-0000-0001}\nroot:\n  sequence:\n"
    "    memory: true\n    children:\n"
    '      - locate_rfid: {tag: "{target}", estimate: "{estimate}"}\n'
    '      - rf_visual_servo: {target: "{estimate}"}\n'
)
#: A scene whose target a box hides from the start view: the servo has to explore.
BEHIND_BOX = Path(__file__).resolve().parents[1] / "docs" / "scenes" / "behind_box.yaml"


def servo_tree(folder: Path) -> Path:
    """A tree file that locates the target and explores until eq. (2) holds."""
    path = folder / "servo.yaml"
    path.write_text(SERVO_TREE)
    return path


def fake_cell_world(sim: Any, seed: int = 0, dry_run: bool = False, logger: Any = NULL_LOGGER) -> FakeCellWorld:
    """Every adapter of a cell, each over its fake, around a simulated world."""
    rng = np.random.default_rng(seed)
    rtde = FakeRTDE(sim.robot)
    robotiq = robotiq_server(sim.robot)

    def reads() -> list:
        positions = {tag_epc(e): p for e, p in sim.ground_truth.tag_positions().items()}
        return synthesise_reads(positions, cell.rfid, sim.rfid.model, rng)

    llrp = FakeLLRPReader(reads)
    cell = sim_cell(sim, llrp.port)
    gripper = RobotiqSocketGripper("127.0.0.1", robotiq.port)
    arm = URArm(rtde.control, rtde.receive, gripper, cell, dry_run=dry_run)
    frames = SimFrames(sim.camera)
    camera = RealSenseCamera(frames, 0.001, arm.camera_pose, lambda: sim.sim_time)
    reader = LLRPReader("127.0.0.1", tuple(a.id for a in cell.rfid.antennas), port=llrp.port)
    rfid = LLRPRFIDReader(reader, cell, lambda: sim.sim_time)
    fakes = {"rtde": rtde, "robotiq": robotiq, "llrp": llrp, "frames": frames, "gripper": gripper}
    return FakeCellWorld(sim, cell, fakes, robot=arm, camera=camera, rfid=rfid, logger=logger)

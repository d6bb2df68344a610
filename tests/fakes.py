"""The test doubles every test module shares: no simulator, deterministic, fast.

- :class:`ClockWorld`: a world of nothing but a clock and a notebook, for the framework's tests
  (runtime, tree language, CLI) with the fake skills of :mod:`fake_skills`.
- :class:`BoxWorld` (:class:`FakeRobot`, :class:`FakeRFID`, :class:`FakeCamera`): the interfaces
  implemented with boxes, for skill logic: the tool moves a bounded distance per tick toward its
  target, closing jaws hold the box between them, a released box falls onto what is below, the RF
  reader reads box centres with Gaussian noise, and the camera renders top faces straight down.
  The end-to-end tests use the pybullet world instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rfgrasp_bt.interfaces import CameraFrame, Place, TagEstimate, TagInfo


class ClockWorld:
    """A clock and a notebook: ``records`` holds (label, value) pairs the ``record`` skill saw."""

    robot: Any = None
    camera: Any = None
    rfid: Any = None

    def __init__(self, control_period: float = 0.1, interrupt_at_tick: int | None = None) -> None:
        self._period = control_period
        self._time = 0.0
        self.steps = 0
        self.records: list[tuple[str, Any]] = []
        self.closed = False
        self.interrupt_at_tick = interrupt_at_tick

    @property
    def control_period(self) -> float:
        return self._period

    @property
    def sim_time(self) -> float:
        return self._time

    def step(self) -> None:
        self.steps += 1
        self._time = self.steps * self._period
        if self.interrupt_at_tick is not None and self.steps >= self.interrupt_at_tick:
            raise KeyboardInterrupt

    def places(self) -> dict[str, Place]:
        return {}

    def metrics(self) -> dict[str, float]:
        return {"travelled_distance": 0.5 * self.steps, "collisions": 0.0}

    def close(self) -> None:
        self.closed = True


SPEED = 0.03  # m per tick


@dataclass
class Box:
    name: str
    center: np.ndarray
    half: np.ndarray
    epc: str | None = None
    attributes: dict = field(default_factory=dict)

    @property
    def top(self) -> float:
        return float(self.center[2] + self.half[2])


class FakeRobot:
    joint_names = ("j1", "j2", "j3", "j4", "j5", "j6")

    def __init__(self, world: BoxWorld) -> None:
        self.world = world
        self.pose = np.eye(4)
        self.pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
        self.pose[:3, 3] = (0.0, 0.0, 0.45)
        self.target = self.pose.copy()
        self.opening = 0.085
        self.opening_target = 0.085
        self.held: Box | None = None
        self.reachable = True

    def joint_positions(self) -> np.ndarray:
        return np.zeros(6)

    def tool_pose(self) -> np.ndarray:
        return self.pose.copy()

    def command_joints(self, q_target: np.ndarray) -> None:
        """Joint moves are not modelled: the fake moves only in Cartesian space."""

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        if not self.reachable:
            return False
        self.target = np.array(pose, dtype=float)
        return True

    def solve_ik(self, pose: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray | None:
        return np.zeros(6) if self.reachable else None

    def motion_done(self) -> bool:
        return bool(np.allclose(self.pose, self.target, atol=1e-6) and self.opening == self.opening_target)

    def command_gripper(self, opening: float) -> None:
        self.opening_target = float(opening)
        if opening > self.opening and self.held is not None:
            self.world.drop(self.held)
            self.held = None

    def gripper_opening(self) -> float:
        return self.opening

    def stop(self) -> None:
        self.target = self.pose.copy()

    def step(self) -> None:
        start = self.pose[:3, 3].copy()
        delta = self.target[:3, 3] - start
        distance = float(np.linalg.norm(delta))
        self.pose[:3, :3] = self.target[:3, :3]
        self.pose[:3, 3] = self.target[:3, 3] if distance <= SPEED else start + delta * SPEED / distance
        self.world.travelled += float(np.linalg.norm(self.pose[:3, 3] - start))
        if self.opening_target < self.opening and self.held is None:
            self.held = self.world.box_between_jaws(self.pose[:3, 3])
        if self.held is not None and self.opening_target < self.opening:
            self.opening = float(2 * min(self.held.half[:2]))
            self.opening_target = self.opening
        else:
            self.opening = self.opening_target
        if self.held is not None:
            self.held.center = self.pose[:3, 3] + np.array([0.0, 0.0, 0.0])


class FakeRFID:
    def __init__(self, world: BoxWorld, noise: float = 0.005) -> None:
        self.world = world
        self.noise = noise
        self.rng = np.random.default_rng(0)
        self.silent: set[str] = set()
        #: added to every estimate: a reader whose fix a multipath reflection pulls aside
        self.bias = np.zeros(3)

    def inventory(self) -> list[TagInfo]:
        return [TagInfo(b.epc, b.attributes) for b in self.world.boxes if b.epc and b.epc not in self.silent]

    def locate(self, epc: str) -> TagEstimate | None:
        for box in self.world.boxes:
            if box.epc == epc and epc not in self.silent:
                position = box.center + self.bias + self.rng.normal(0.0, self.noise, 3)
                return TagEstimate(epc, position, np.eye(3) * self.noise**2, antennas_used=4)
        return None


class FakeCamera:
    #: 320 x 240 pixels, about 2 mm each on the table from the look-down height (as the simulator's camera).
    intrinsics = np.array([[240.0, 0.0, 160.0], [0.0, 240.0, 120.0], [0.0, 0.0, 1.0]])

    def __init__(self, world: BoxWorld) -> None:
        self.world = world

    def capture(self) -> CameraFrame:
        """Top faces of every box and the table, seen straight down from above the tool."""
        eye = self.world.robot.pose[:3, 3] + np.array([0.0, 0.0, 0.105])
        K = self.intrinsics
        v, u = np.mgrid[0:240, 0:320]
        rx, ry = (u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1]
        depth = np.full((240, 320), eye[2], dtype=np.float64)  # the table top at z = 0
        for box in sorted(self.world.boxes, key=lambda b: b.top):
            d = eye[2] - box.top
            if d <= 0:
                continue
            x, y = eye[0] + rx * d, eye[1] - ry * d
            inside = (np.abs(x - box.center[0]) <= box.half[0]) & (np.abs(y - box.center[1]) <= box.half[1])
            depth[inside] = np.minimum(depth[inside], d)
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = eye
        return CameraFrame(np.zeros((240, 320, 3), np.uint8), depth.astype(np.float32), K, T)


class BoxWorld:
    """The interfaces implemented with boxes (see the module docstring)."""

    control_period = 0.05

    def __init__(self, boxes: list[Box], places: dict[str, Place] | None = None) -> None:
        self.boxes = boxes
        self._places = places or {}
        self.travelled = 0.0
        self.sim_time = 0.0
        self.robot = FakeRobot(self)
        self.rfid = FakeRFID(self)
        self.camera = FakeCamera(self)

    def step(self) -> None:
        self.robot.step()
        self.sim_time += self.control_period

    def places(self) -> dict[str, Place]:
        return dict(self._places)

    def metrics(self) -> dict[str, float]:
        return {"travelled_distance": self.travelled}

    def close(self) -> None:
        """Nothing to release."""

    def box_between_jaws(self, tip: np.ndarray) -> Box | None:
        for box in sorted(self.boxes, key=lambda b: -b.top):
            inside_xy = np.all(np.abs(tip[:2] - box.center[:2]) <= box.half[:2])
            if inside_xy and box.center[2] - box.half[2] <= tip[2] <= box.top:
                return box
        return None

    def drop(self, box: Box) -> None:
        """The released box falls onto the highest surface under it (a bin floor, another box, the table)."""
        floor = 0.0
        for place in self._places.values():
            if place.contains(np.array([*box.center[:2], place.center[2]])):
                floor = max(0.0, float(place.center[2] - 2 * place.half_extents[2]))
        for other in self.boxes:
            overlaps = np.all(np.abs(box.center[:2] - other.center[:2]) <= box.half[:2] + other.half[:2])
            if other is not box and overlaps and other.top <= box.center[2]:
                floor = max(floor, other.top)
        box.center = np.array([box.center[0], box.center[1], floor + box.half[2]])

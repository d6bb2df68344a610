"""The thin hardware interface that skills program against.

Skills never import the simulator: they talk to a :class:`Robot`, a :class:`Camera` and an
:class:`RFIDReader`. The pybullet world in ``rfgrasp_bt.sim`` implements all three; a real UR5e,
RealSense and RFID reader can implement the same protocols through adapters.

Conventions (shared by every module):

- World frame: origin at the centre of the table top, x away from the robot, y to the robot's left,
  z up, metres. Poses are 4x4 homogeneous matrices (``numpy`` float64).
- Control is tick-based: skills *command* motions (non-blocking) and the runtime advances the world
  by one control period per tick with :meth:`World.step`. A skill polls :meth:`Robot.motion_done`.
- Faults: an implementation that can no longer do what was asked (a protective stop, a lost
  connection, a reader that stopped answering) raises :class:`HardwareFault` from the call, at once;
  the skill's node becomes FAILURE with the reason (``Skill.tick``), never a hang. Speed and
  acceleration limits belong to the implementation (a cell file configures them), not to skills.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = [
    "CameraFrame",
    "TagEstimate",
    "TagInfo",
    "Robot",
    "Camera",
    "RFIDReader",
    "Place",
    "World",
    "HardwareFault",
]


class HardwareFault(RuntimeError):
    """A device cannot go on (protective stop, emergency stop, lost connection): the calling node fails."""


@dataclass(frozen=True)
class CameraFrame:
    """One RGB-D frame with the calibration needed to fuse it into a map.

    ``depth`` is metric (metres along the optical axis); pixels with no return are 0.
    ``T_world_camera`` maps camera coordinates (OpenCV convention: x right, y down, z forward)
    into the world frame; :attr:`extrinsic` is its inverse, the world-to-camera matrix open3d expects.
    """

    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32, metres, 0 = invalid
    intrinsics: np.ndarray  # (3, 3) float64, pinhole K
    T_world_camera: np.ndarray  # (4, 4) float64
    depth_range: tuple[float, float] = (0.1, 2.0)
    time: float = 0.0

    @property
    def width(self) -> int:
        return int(self.depth.shape[1])

    @property
    def height(self) -> int:
        return int(self.depth.shape[0])

    @property
    def extrinsic(self) -> np.ndarray:
        """World-to-camera transform."""
        return np.linalg.inv(self.T_world_camera)


@dataclass(frozen=True)
class TagEstimate:
    """An RF localisation result: where a tag is, and how sure the reader is."""

    epc: str
    position: np.ndarray  # (3,) world frame, metres
    covariance: np.ndarray  # (3, 3) m^2
    time: float = 0.0
    antennas_used: int = 0

    @property
    def std(self) -> np.ndarray:
        """Per-axis standard deviation (m)."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))


@dataclass(frozen=True)
class TagInfo:
    """What the reader's inventory knows about a tag: its EPC and the product attributes bound to it."""

    epc: str
    attributes: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Place:
    """A named, known location of the work cell (a sorting bin, a set-aside area)."""

    name: str
    center: np.ndarray  # (3,) world frame: centre of the opening at rim height
    half_extents: np.ndarray  # (3,) inner half sizes

    def contains(self, point: np.ndarray, margin: float = 0.0, below_floor: bool = False) -> bool:
        """Whether a point lies inside the place's box (below the rim, inside the walls).

        ``below_floor``: a point under the floor, inside the walls, counts too. For an RF fix in a place
        that stands on the table: nothing inside its walls lies below its floor, and height is the
        reader's weakest axis (a stress-suite fix read a tag in a bin 9 cm too low)."""
        low = self.center - self.half_extents - margin
        high = self.center + self.half_extents + margin
        low[2] = -np.inf if below_floor else self.center[2] - 2 * self.half_extents[2] - margin
        high[2] = self.center[2] + margin
        return bool(np.all(point >= low) and np.all(point <= high))


@runtime_checkable
class Robot(Protocol):
    """A 6-DOF arm with a parallel-jaw gripper, commanded without blocking."""

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    def joint_positions(self) -> np.ndarray:
        """Measured joint angles (6,), radians."""
        ...

    def tool_pose(self) -> np.ndarray:
        """World pose (4x4) of the tool centre point between the fingertips."""
        ...

    def camera_pose(self) -> np.ndarray:
        """World pose (4x4) of the wrist camera's optical frame (OpenCV axes), from the hand-eye calibration."""
        ...

    def command_joints(self, q_target: np.ndarray) -> None:
        """Start moving to a joint target; the world interpolates within the velocity limits."""
        ...

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        """Start moving the tool to a world pose through IK; False when no IK solution is found.

        ``linear=True`` moves the tool along a straight Cartesian line (approach and descent);
        otherwise the motion is interpolated in joint space.
        """
        ...

    def solve_ik(self, pose: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray | None:
        """Joint angles that put the tool at ``pose``, or None."""
        ...

    def motion_done(self) -> bool:
        """True once the last commanded motion (arm and gripper) has settled."""
        ...

    def command_gripper(self, opening: float) -> None:
        """Start moving the fingers to a jaw opening in metres (0 closes, 0.085 is fully open)."""
        ...

    def gripper_opening(self) -> float:
        """Measured jaw opening in metres."""
        ...

    def stop(self) -> None:
        """Decelerate to a halt and hold the current position (arm and gripper)."""
        ...


@runtime_checkable
class Camera(Protocol):
    """An eye-in-hand RGB-D camera."""

    def capture(self) -> CameraFrame: ...

    @property
    def intrinsics(self) -> np.ndarray: ...


@runtime_checkable
class RFIDReader(Protocol):
    """A fixed-mount RFID micro-location reader with several antennas."""

    def inventory(self) -> list[TagInfo]:
        """The tags that answered this inventory round."""
        ...

    def locate(self, epc: str) -> TagEstimate | None:
        """Localise one tag; None when it was not read this round."""
        ...


@runtime_checkable
class World(Protocol):
    """What the runtime needs from whatever implements the interfaces (simulation or hardware)."""

    robot: Robot
    camera: Camera
    rfid: RFIDReader

    @property
    def control_period(self) -> float: ...

    @property
    def sim_time(self) -> float: ...

    def step(self) -> None:
        """Advance one control period."""
        ...

    def places(self) -> dict[str, Place]:
        """The work cell's known places (bins, set-aside areas), as a deployment would configure them."""
        ...

    def metrics(self) -> dict[str, float]:
        """Task-independent measurements: travelled distance of the tool tip, collisions, ..."""
        ...

    def close(self) -> None: ...

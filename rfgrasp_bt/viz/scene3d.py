"""3D pieces of the run view: the arm from its kinematics, growing paths, the camera's clipped cloud.

The arm is drawn from the same description the simulator's URDF is generated from
(``kinematics.link_cylinders``, ``GripperGeometry``): the parts' sizes once, then per tick the poses
forward kinematics gives for the joint angles. A path that grows every tick is logged in pieces of
at most ``PathStrip.piece`` points (the last piece is re-logged as it grows), so the recording grows
linearly with the path, not quadratically.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr
from scipy.spatial.transform import Rotation

from .. import kinematics
from ..config import WORKSPACE, Workspace
from ..interfaces import CameraFrame
from ..kinematics import GRIPPER, UR5E, ArmModel, GripperGeometry, LinkCylinder
from .logger import RerunLogger

__all__ = ["ArmView", "PathStrip", "workspace_cloud", "transform"]

_TUBE = (175, 178, 185)
_HOUSING = (70, 120, 200)
_GRIPPER = (45, 45, 50)
_FINGER = (150, 150, 155)


def transform(T: np.ndarray) -> rr.Transform3D:
    """A 4x4 pose as a rerun transform."""
    return rr.Transform3D(
        translation=T[:3, 3], quaternion=rr.Quaternion(xyzw=Rotation.from_matrix(T[:3, :3]).as_quat())
    )


def _rz(angle: float) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _poses(poses: list[np.ndarray]) -> dict[str, Any]:
    return {
        "centers": [T[:3, 3] for T in poses],
        "quaternions": [rr.Quaternion(xyzw=q) for q in Rotation.from_matrix([T[:3, :3] for T in poses]).as_quat()],
    }


class ArmView:
    """The arm under ``world/arm/...``: link cylinders from joint angles, gripper boxes from the opening.

    ``world/arm/links`` (``Cylinders3D``) and ``world/arm/gripper`` (``Boxes3D``) log their sizes and
    colours once (static) and, per tick in which the arm moved, only the world poses of their parts:
    two log calls a tick, whatever the number of parts.
    """

    def __init__(
        self, logger: RerunLogger, base: np.ndarray, arm: ArmModel = UR5E, gripper: GripperGeometry = GRIPPER
    ) -> None:
        self.logger = logger
        self.base = np.asarray(base, dtype=float)
        self.arm = arm
        self.gripper = gripper
        #: (link index: -1 for the base, 0.. for DH frames turned by q; cylinder; pose in that frame)
        self._cylinders: list[tuple[int, LinkCylinder, np.ndarray]] = [
            (-1, kinematics.BASE_CYLINDER, kinematics.BASE_CYLINDER.pose())
        ]
        for i, cylinders in enumerate(kinematics.link_cylinders(arm)):
            self._cylinders += [(i, c, c.pose()) for c in cylinders]
        self._last: tuple[np.ndarray, float] | None = None

    def log_static(self) -> None:
        cylinders = [c for _, c, _ in self._cylinders]
        self.logger.log(
            "world/arm/links",
            rr.Cylinders3D.from_fields(
                lengths=[c.length for c in cylinders],
                radii=[c.radius for c in cylinders],
                colors=[_HOUSING if c.housing else _TUBE for c in cylinders],
                fill_mode="solid",
            ),
            static=True,
        )
        g = self.gripper
        self.logger.log(
            "world/arm/gripper",
            rr.Boxes3D.from_fields(
                half_sizes=[
                    np.multiply(size, 0.5)
                    for size in (g.palm_size, g.finger_size, g.finger_size, kinematics.CAMERA_BODY_SIZE)
                ],
                colors=[_GRIPPER, _FINGER, _FINGER, _GRIPPER],
                fill_mode="solid",
            ),
            static=True,
        )

    def log(self, q: np.ndarray, opening: float) -> None:
        """The pose for joint angles ``q`` and a jaw ``opening`` (m); nothing when neither moved."""
        q = np.asarray(q, dtype=float)
        if self._last is not None and np.abs(q - self._last[0]).max() < 1e-4 and abs(opening - self._last[1]) < 5e-4:
            return
        self._last = (q.copy(), float(opening))
        dh = kinematics.link_frames(q, self.base, self.arm)
        frames = [self.base] + [dh[i] @ _rz(theta) for i, theta in enumerate(q)]  # link i: DH frame i turned by q_i
        flange = dh[-1]
        poses = [frames[link + 1] @ local for link, _, local in self._cylinders]
        self.logger.log("world/arm/links", rr.Cylinders3D.from_fields(**_poses(poses)))
        g = self.gripper
        fx, _, fz = g.finger_size
        parts = [_translated(0.0, 0.0, g.palm_size[2] / 2)]
        for sign in (1.0, -1.0):
            parts.append(_translated(sign * (opening / 2 + fx / 2), 0.0, g.finger_base_z + fz / 2))
        parts.append(self.arm.flange_to_camera @ _translated(0.0, 0.0, -kinematics.CAMERA_BODY_BEHIND))
        self.logger.log("world/arm/gripper", rr.Boxes3D.from_fields(**_poses([flange @ part for part in parts])))


def _translated(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


class PathStrip:
    """A path that grows by a point whenever the tracked position moved ``spacing`` m, drawn as a line strip."""

    piece = 200

    def __init__(
        self,
        logger: RerunLogger,
        entity: str,
        color: tuple[int, int, int],
        radius: float = 0.003,
        spacing: float = 0.004,
    ) -> None:
        self.logger = logger
        self.entity = entity
        self.color = color
        self.radius = radius
        self.spacing = spacing
        self.points: list[np.ndarray] = []
        self._piece_start = 0

    def add(self, point: np.ndarray) -> None:
        point = np.asarray(point, dtype=float)
        if self.points and np.linalg.norm(point - self.points[-1]) < self.spacing:
            return
        self.points.append(point.copy())
        if len(self.points) - self._piece_start > self.piece:
            self._piece_start = len(self.points) - 1  # the new piece starts where the old one ends
        piece = np.array(self.points[max(self._piece_start - 1, 0) :])
        if len(piece) > 1:
            index = self._piece_start // self.piece
            self.logger.log(
                f"{self.entity}/{index:03d}", rr.LineStrips3D([piece], colors=[self.color], radii=self.radius)
            )


def workspace_cloud(
    frame: CameraFrame, workspace: Workspace = WORKSPACE, height: float = 0.45, stride: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """The frame's depth as world points with their colours, kept only above the table and below ``height``.

    Far returns (the floor, the room beyond the table) would otherwise make a slab the size of the
    room that the 3D view zooms out to include.
    """
    depth = np.asarray(frame.depth)[::stride, ::stride]
    rgb = np.asarray(frame.rgb)[::stride, ::stride]
    rows, cols = np.nonzero(depth > 0)
    z = depth[rows, cols]
    K = np.asarray(frame.intrinsics)
    u, v = cols * stride, rows * stride
    camera = np.column_stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z])
    T = np.asarray(frame.T_world_camera)
    world = camera @ T[:3, :3].T + T[:3, 3]
    (x0, x1), (y0, y1) = workspace.x_range, workspace.y_range
    inside = (
        (world[:, 0] >= x0) & (world[:, 0] <= x1) & (world[:, 1] >= y0) & (world[:, 1] <= y1)
        & (world[:, 2] >= -0.01) & (world[:, 2] <= height)
    )  # fmt: skip
    return world[inside], rgb[rows, cols][inside]

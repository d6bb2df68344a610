"""Logging the simulated scene to rerun under ``world/...`` through the shared ``RerunLogger``.

Static geometry (table, pedestal, occluders, bins, antennas) is logged once; every moving thing
(blocks, cover plates) logs its shape once in its own frame and then a ``Transform3D`` per tick
when it moved; the arm is :class:`rfgrasp_bt.viz.scene3d.ArmView` (drawn from the kinematics the
URDF is generated from) and the tool path a growing line strip. Camera frames log the frustum
(``Pinhole`` + ``Transform3D``) with RGB and depth images, and the depth as a point cloud clipped to
the workspace (``perception/cloud``); tag estimates log an ellipsoid of two standard deviations.
Nothing is computed when the logger is disabled.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pybullet as p
import rerun as rr
from scipy.spatial.transform import Rotation

from rfgrasp_bt.interfaces import CameraFrame, TagEstimate
from rfgrasp_bt.viz.logger import RerunLogger
from rfgrasp_bt.viz.scene3d import ArmView, PathStrip, transform, workspace_cloud

from .bodies import Geometry

if TYPE_CHECKING:
    from .world import SimWorld

__all__ = ["SceneLogger"]

_GROUPS = {"object": "objects", "cover": "covers", "occluder": "occluders", "bin": "bins"}


def _color(rgb: tuple[float, float, float]) -> list[int]:
    return [int(255 * c) for c in rgb]


def _shape(geometry: Geometry, color: list[int]) -> list[object]:
    """Archetypes that draw one primitive in its parent's frame."""
    q = Rotation.from_matrix(geometry.pose[:3, :3]).as_quat()
    center = geometry.pose[:3, 3]
    if geometry.kind == "box":
        return [
            rr.Boxes3D(
                centers=[center],
                half_sizes=[geometry.half_extents],
                quaternions=[rr.Quaternion(xyzw=q)],
                colors=[color],
                fill_mode="solid",
            )
        ]
    if geometry.kind == "cylinder":
        return [
            rr.Cylinders3D(
                lengths=[2 * geometry.half_extents[2]],
                radii=[geometry.radius],
                centers=[center],
                quaternions=[rr.Quaternion(xyzw=q)],
                colors=[color],
                fill_mode="solid",
            )
        ]
    assert geometry.vertices is not None and geometry.indices is not None
    vertices = geometry.vertices @ geometry.pose[:3, :3].T + center
    return [rr.Mesh3D(vertex_positions=vertices, triangle_indices=geometry.indices, albedo_factor=color)]


class SceneLogger:
    def __init__(self, logger: RerunLogger, world: SimWorld) -> None:
        self._log = logger
        self._w = world
        self._last: dict[str, np.ndarray] = {}
        self._arm = ArmView(logger, world.robot.base_pose, world.robot.arm, world.robot.gripper)
        self._tcp_path = PathStrip(logger, "world/tcp_path", (255, 200, 0))

    @property
    def enabled(self) -> bool:
        return self._log.enabled

    def _entity(self, name: str, kind: str) -> str:
        return f"world/{_GROUPS.get(kind, kind)}/{name}" if kind in _GROUPS else f"world/{name}"

    def log_static(self) -> None:
        if not self.enabled:
            return
        w = self._w
        self._log.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for name, body in w.bodies.items():
            entity = self._entity(name, body.kind)
            for link, shapes in body.geometries.items():
                path = entity if link == -1 else f"{entity}/plate_{link + 1}"
                if body.kind == "cover" and link == -1:
                    path = f"{entity}/plate_0"
                for k, geometry in enumerate(shapes):
                    for archetype in _shape(geometry, _color(body.color)):
                        self._log.log(f"{path}/shape_{k}", archetype, static=True)
            if body.static:
                pos, orn = p.getBasePositionAndOrientation(body.body_id, physicsClientId=w.client)
                T = np.eye(4)
                T[:3, :3] = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
                T[:3, 3] = pos
                self._log.log(entity, transform(T), static=True)
        self._arm.log_static()
        self._log.log(
            "world/rf/antennas",
            rr.Points3D(
                w.rfid.antennas,
                radii=0.02,
                colors=[[230, 60, 200]],
                labels=["antenna"] * len(w.rfid.antennas),
                show_labels=False,
            ),
            static=True,
        )

    def log_dynamic(self) -> None:
        if not self.enabled:
            return
        w = self._w
        for name, body in w.bodies.items():
            if body.static:
                continue
            entity = self._entity(name, body.kind)
            if body.kind == "cover":
                for k, T in enumerate(w.ground_truth.cover_poses()[name]):
                    self._log_moved(f"{entity}/plate_{k}", T)
            else:
                self._log_moved(entity, w.ground_truth.object_pose(name))
        r = w.robot
        self._arm.log(r.joint_positions(), r.gripper_opening())
        self._tcp_path.add(r.tool_pose()[:3, 3])

    def _log_moved(self, entity: str, T: np.ndarray) -> None:
        last = self._last.get(entity)
        if last is not None and np.abs(last - T).max() < 1e-4:
            return
        self._last[entity] = T
        self._log.log(entity, transform(T))

    def log_frame(self, frame: CameraFrame) -> None:
        if not self.enabled:
            return
        self._log.log("world/camera", transform(frame.T_world_camera))
        self._log.log(
            "world/camera",
            rr.Pinhole(
                image_from_camera=frame.intrinsics, resolution=[frame.width, frame.height], image_plane_distance=0.1
            ),
        )
        self._log.log("world/camera/rgb", rr.Image(frame.rgb))
        self._log.log("world/camera/depth", rr.DepthImage(frame.depth, meter=1.0))
        points, colors = workspace_cloud(frame)
        self._log.log("perception/cloud", rr.Points3D(points, colors=colors, radii=0.002))

    def log_tag(self, estimate: TagEstimate) -> None:
        if not self.enabled:
            return
        values, vectors = np.linalg.eigh(estimate.covariance)
        if np.linalg.det(vectors) < 0:
            vectors[:, 0] *= -1
        q = Rotation.from_matrix(vectors).as_quat()
        self._log.log(
            f"world/rf/tags/{estimate.epc}",
            rr.Ellipsoids3D(
                centers=[estimate.position],
                half_sizes=[2 * np.sqrt(np.clip(values, 0, None))],
                quaternions=[rr.Quaternion(xyzw=q)],
                colors=[[230, 60, 200]],
                labels=[estimate.epc],
            ),
        )

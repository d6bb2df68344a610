"""Logging the simulated scene to rerun under ``world/...`` through the shared ``RerunLogger``.

Static geometry (table, pedestal, occluders, bins, antennas) is logged once; every moving thing
(blocks, cover plates, robot links) logs its shape once in its own frame and then a
``Transform3D`` per tick when it moved. Camera frames log the frustum (``Pinhole`` +
``Transform3D``) with RGB and depth images; tag estimates log an ellipsoid of two standard
deviations. Nothing is computed when the logger is disabled.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pybullet as p
import rerun as rr
from scipy.spatial.transform import Rotation

from rfgrasp_bt.interfaces import CameraFrame, TagEstimate
from rfgrasp_bt.viz.logger import RerunLogger

from .bodies import Geometry

if TYPE_CHECKING:
    from .world import SimWorld

__all__ = ["SceneLogger"]

_GROUPS = {"object": "objects", "cover": "covers", "occluder": "occluders", "bin": "bins"}


def _color(rgb: tuple[float, float, float]) -> list[int]:
    return [int(255 * c) for c in rgb]


def _transform(T: np.ndarray) -> rr.Transform3D:
    return rr.Transform3D(
        translation=T[:3, 3], quaternion=rr.Quaternion(xyzw=Rotation.from_matrix(T[:3, :3]).as_quat())
    )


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
                self._log.log(entity, _transform(T), static=True)
        r = w.robot
        for link_name, link in r.link_index.items():
            for k, geometry in enumerate(_robot_link_shapes(w, link)):
                for archetype in _shape(geometry, [90, 120, 170]):
                    self._log.log(f"world/robot/{link_name}/shape_{k}", archetype, static=True)
        self._log.log(
            "world/rf/antennas",
            rr.Points3D(
                w.rfid.antennas, radii=0.02, colors=[[230, 60, 200]], labels=["antenna"] * len(w.rfid.antennas)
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
        for link_name, link in r.link_index.items():
            st = p.getLinkState(r.body_id, link, computeForwardKinematics=True, physicsClientId=w.client)
            T = np.eye(4)
            # Collision shapes are given relative to the link's inertial frame, so log that frame.
            T[:3, :3] = np.array(p.getMatrixFromQuaternion(st[1])).reshape(3, 3)
            T[:3, 3] = st[0]
            self._log_moved(f"world/robot/{link_name}", T)
        self._log.log("world/tcp_path", rr.Points3D([r.tool_pose()[:3, 3]], radii=0.003, colors=[[255, 200, 0]]))

    def _log_moved(self, entity: str, T: np.ndarray) -> None:
        last = self._last.get(entity)
        if last is not None and np.abs(last - T).max() < 1e-4:
            return
        self._last[entity] = T
        self._log.log(entity, _transform(T))

    def log_frame(self, frame: CameraFrame) -> None:
        if not self.enabled:
            return
        self._log.log("world/camera", _transform(frame.T_world_camera))
        self._log.log(
            "world/camera",
            rr.Pinhole(
                image_from_camera=frame.intrinsics, resolution=[frame.width, frame.height], image_plane_distance=0.1
            ),
        )
        self._log.log("world/camera/rgb", rr.Image(frame.rgb))
        self._log.log("world/camera/depth", rr.DepthImage(frame.depth, meter=1.0))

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


def _robot_link_shapes(world: SimWorld, link: int) -> list[Geometry]:
    """The robot link's collision primitives, in the link's inertial frame (pybullet's shape data)."""
    shapes = []
    for s in p.getCollisionShapeData(world.robot.body_id, link, physicsClientId=world.client):
        kind, dims, pos, orn = s[2], s[3], s[5], s[6]
        T = np.eye(4)
        T[:3, :3] = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        T[:3, 3] = pos
        if kind == p.GEOM_BOX:
            shapes.append(Geometry("box", T, (dims[0] / 2, dims[1] / 2, dims[2] / 2)))
        elif kind == p.GEOM_CYLINDER:
            shapes.append(Geometry("cylinder", T, (dims[1], dims[1], dims[0] / 2), dims[1]))
    return shapes

"""Build the scene's pybullet bodies (table, pedestal, blocks, occluders, covers, bins) from specs.

Each builder returns a :class:`Body` record with the pybullet id, what it is and a description of
its geometry (shared by the rerun scene logger), so nothing else needs to query pybullet for shapes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from rfgrasp_bt.config import WORKSPACE

from .scenario import BinSpec, CoverSpec, ObjectSpec, OccluderSpec

__all__ = [
    "Body",
    "Geometry",
    "TABLE_THICKNESS",
    "PEDESTAL_RADIUS",
    "make_table",
    "make_pedestal",
    "make_object",
    "make_occluder",
    "make_cover",
    "make_bin",
    "quat_yaw",
]

TABLE_THICKNESS = 0.05
PEDESTAL_RADIUS = WORKSPACE.pedestal_radius
OBJECT_FRICTION = 1.0


@dataclass(frozen=True)
class Geometry:
    """One primitive in a body's (or link's) frame: ``box`` (half extents), ``cylinder`` (radius, half
    height) or ``mesh`` (vertices, triangle indices)."""

    kind: str
    pose: np.ndarray  # 4x4 in the body / link frame
    half_extents: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    vertices: np.ndarray | None = None
    indices: np.ndarray | None = None


@dataclass
class Body:
    """A simulated body and what the world needs to know about it."""

    name: str
    body_id: int
    kind: str  # table, pedestal, object, occluder, cover, bin
    color: tuple[float, float, float]
    geometries: dict[int, list[Geometry]] = field(default_factory=dict)  # link index (-1 = base) -> shapes
    static: bool = True
    spec: object | None = None


def quat_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def _pose(xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def _static_boxes(
    client: int,
    boxes: list[tuple[tuple[float, float, float], tuple[float, float, float]]],
    position: tuple[float, float, float],
    yaw: float,
    color: tuple[float, float, float],
) -> int:
    """One static body made of boxes ((half extents, centre offset) pairs)."""
    halves = [list(h) for h, _ in boxes]
    offsets = [list(o) for _, o in boxes]
    collision = p.createCollisionShapeArray(
        [p.GEOM_BOX] * len(boxes), halfExtents=halves, collisionFramePositions=offsets, physicsClientId=client
    )
    visual = p.createVisualShapeArray(
        [p.GEOM_BOX] * len(boxes),
        halfExtents=halves,
        visualFramePositions=offsets,
        rgbaColors=[[*color, 1.0]] * len(boxes),
        physicsClientId=client,
    )
    body = p.createMultiBody(0.0, collision, visual, list(position), quat_yaw(yaw), physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=0.8, physicsClientId=client)
    return body


def make_table(client: int) -> Body:
    (x0, x1), (y0, y1) = WORKSPACE.x_range, WORKSPACE.y_range
    half = ((x1 - x0) / 2, (y1 - y0) / 2, TABLE_THICKNESS / 2)
    center = ((x0 + x1) / 2, (y0 + y1) / 2, -TABLE_THICKNESS / 2)
    color = (0.80, 0.80, 0.78)
    body = _static_boxes(client, [(half, (0.0, 0.0, 0.0))], center, 0.0, color)
    return Body("table", body, "table", color, {-1: [Geometry("box", np.eye(4), half)]})


def make_pedestal(client: int) -> Body:
    """The robot's pedestal, set into the table: from the table top up to the robot base."""
    height = WORKSPACE.robot_base[2]
    col = p.createCollisionShape(p.GEOM_CYLINDER, radius=PEDESTAL_RADIUS, height=height, physicsClientId=client)
    color = (0.3, 0.3, 0.32)
    vis = p.createVisualShape(
        p.GEOM_CYLINDER, radius=PEDESTAL_RADIUS, length=height, rgbaColor=[*color, 1], physicsClientId=client
    )
    x, y, _ = WORKSPACE.robot_base
    body = p.createMultiBody(0.0, col, vis, [x, y, height / 2], physicsClientId=client)
    geometry = Geometry("cylinder", np.eye(4), (PEDESTAL_RADIUS, PEDESTAL_RADIUS, height / 2), PEDESTAL_RADIUS)
    return Body("pedestal", body, "pedestal", color, {-1: [geometry]})


def prism_mesh(length: float, width: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A lying triangular prism (a wedge): triangle in y-z, extruded along x; centred on its bounding box."""
    v = []
    for x in (-length / 2, length / 2):
        v += [(x, -width / 2, -height / 2), (x, width / 2, -height / 2), (x, 0.0, height / 2)]
    faces = [(0, 2, 1), (3, 4, 5), (0, 1, 4), (0, 4, 3), (1, 2, 5), (1, 5, 4), (2, 0, 3), (2, 3, 5)]
    return np.array(v, dtype=float), np.array(faces, dtype=np.int32)


def object_geometry(spec: ObjectSpec) -> tuple[Geometry, tuple[float, float, float]]:
    """The block's geometry and its centre of mass in the body frame."""
    if spec.shape == "box":
        half = (spec.size[0] / 2, spec.size[1] / 2, spec.size[2] / 2)
        return Geometry("box", np.eye(4), half), (0.0, 0.0, 0.0)
    if spec.shape == "cylinder":
        r, h = spec.size[0] / 2, spec.size[1]
        return Geometry("cylinder", np.eye(4), (r, r, h / 2), r), (0.0, 0.0, 0.0)
    vertices, indices = prism_mesh(*spec.size)
    half = (spec.size[0] / 2, spec.size[1] / 2, spec.size[2] / 2)
    return Geometry("mesh", np.eye(4), half, vertices=vertices, indices=indices), (0.0, 0.0, -spec.size[2] / 6)


def make_object(client: int, spec: ObjectSpec, position: np.ndarray, yaw: float) -> Body:
    geometry, com = object_geometry(spec)
    rgba = [*spec.color, 1.0]
    if geometry.kind == "box":
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=geometry.half_extents, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=geometry.half_extents, rgbaColor=rgba, physicsClientId=client)
    elif geometry.kind == "cylinder":
        h = 2 * geometry.half_extents[2]
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=geometry.radius, height=h, physicsClientId=client)
        vis = p.createVisualShape(
            p.GEOM_CYLINDER, radius=geometry.radius, length=h, rgbaColor=rgba, physicsClientId=client
        )
    else:
        assert geometry.vertices is not None and geometry.indices is not None
        verts = geometry.vertices.tolist()
        col = p.createCollisionShape(p.GEOM_MESH, vertices=verts, physicsClientId=client)
        vis = p.createVisualShape(
            p.GEOM_MESH,
            vertices=verts,
            indices=geometry.indices.flatten().tolist(),
            rgbaColor=rgba,
            physicsClientId=client,
        )
    body = p.createMultiBody(
        spec.mass,
        col,
        vis,
        position.tolist(),
        quat_yaw(yaw),
        baseInertialFramePosition=list(com),
        physicsClientId=client,
    )
    p.changeDynamics(
        body,
        -1,
        lateralFriction=OBJECT_FRICTION,
        spinningFriction=0.002,
        rollingFriction=0.0005,
        restitution=0.0,
        physicsClientId=client,
    )
    return Body(spec.name, body, "object", spec.color, {-1: [geometry]}, static=False, spec=spec)


def make_occluder(client: int, spec: OccluderSpec) -> Body:
    half = (spec.size[0] / 2, spec.size[1] / 2, spec.size[2] / 2)
    body = _static_boxes(client, [(half, (0.0, 0.0, 0.0))], (*spec.position, half[2]), spec.yaw, spec.color)
    return Body(spec.name, body, "occluder", spec.color, {-1: [Geometry("box", np.eye(4), half)]}, spec=spec)


def make_bin(client: int, spec: BinSpec) -> Body:
    sx, sy, sz = spec.size
    w = spec.wall
    parts = [
        ((sx / 2, sy / 2, w / 2), (0.0, 0.0, w / 2)),
        ((w / 2, sy / 2, sz / 2), (sx / 2 - w / 2, 0.0, sz / 2)),
        ((w / 2, sy / 2, sz / 2), (-sx / 2 + w / 2, 0.0, sz / 2)),
        ((sx / 2 - w, w / 2, sz / 2), (0.0, sy / 2 - w / 2, sz / 2)),
        ((sx / 2 - w, w / 2, sz / 2), (0.0, -sy / 2 + w / 2, sz / 2)),
    ]
    body = _static_boxes(client, parts, (*spec.position, 0.0), 0.0, spec.color)
    geometries = [Geometry("box", _pose(offset), half) for half, offset in parts]
    return Body(spec.name, body, "bin", spec.color, {-1: geometries}, spec=spec)


def make_cover(client: int, spec: CoverSpec, drop_height: float) -> Body:
    """A chain of hinged plates along the cover's x, hinges about y, spawned flat at ``drop_height``.

    Each plate carries a fold ridge (12 mm thick, 25 mm tall) across its middle: real packing paper
    crumples into such folds, and they are what a parallel jaw can pinch.
    """
    n = spec.segments
    length, width = spec.size
    seg = length / n
    t = spec.thickness
    # Plates overlap their neighbours by 10 % (links of one body do not collide), so bending opens no gaps.
    plate_half = (seg / 2 * 1.1, width / 2, t / 2)
    ridge_half = (0.006, width / 2 * 0.7, 0.0125)
    ridge_offset = (0.0, 0.0, t / 2 + ridge_half[2])
    rgba = [*spec.color, 1.0]

    def shapes(offset: float) -> tuple[int, int]:
        plate = [offset, 0.0, 0.0]
        ridge = [offset, ridge_offset[1], ridge_offset[2]]
        col = p.createCollisionShapeArray(
            [p.GEOM_BOX, p.GEOM_BOX],
            halfExtents=[list(plate_half), list(ridge_half)],
            collisionFramePositions=[plate, ridge],
            physicsClientId=client,
        )
        vis = p.createVisualShapeArray(
            [p.GEOM_BOX, p.GEOM_BOX],
            halfExtents=[list(plate_half), list(ridge_half)],
            visualFramePositions=[plate, ridge],
            rgbaColors=[rgba, rgba],
            physicsClientId=client,
        )
        return col, vis

    # Base = first plate (frame at its centre); link k's frame sits on hinge k, the edge it shares with
    # the plate before it, and its plate extends half a segment beyond the hinge.
    plate_mass = 0.025
    base_col, base_vis = shapes(0.0)
    links = [shapes(seg / 2) for _ in range(n - 1)]
    c, s = math.cos(spec.yaw), math.sin(spec.yaw)
    start = -length / 2 + seg / 2
    base_pos = [spec.position[0] + c * start, spec.position[1] + s * start, drop_height]
    body = p.createMultiBody(
        plate_mass,
        base_col,
        base_vis,
        base_pos,
        quat_yaw(spec.yaw),
        linkMasses=[plate_mass] * (n - 1),
        linkCollisionShapeIndices=[col for col, _ in links],
        linkVisualShapeIndices=[vis for _, vis in links],
        linkPositions=[[seg / 2, 0, 0]] + [[seg, 0, 0]] * (n - 2),
        linkOrientations=[[0, 0, 0, 1]] * (n - 1),
        linkInertialFramePositions=[[seg / 2, 0, 0]] * (n - 1),
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * (n - 1),
        linkParentIndices=[0] + list(range(1, n - 1)),
        linkJointTypes=[p.JOINT_REVOLUTE] * (n - 1),
        linkJointAxis=[[0, 1, 0]] * (n - 1),
        physicsClientId=client,
    )
    for link in range(-1, n - 1):
        p.changeDynamics(body, link, lateralFriction=OBJECT_FRICTION, physicsClientId=client)
    for joint in range(n - 1):
        # A little hinge friction: the sheet drapes, but does not flap.
        p.setJointMotorControl2(body, joint, p.VELOCITY_CONTROL, targetVelocity=0, force=0.01, physicsClientId=client)
    # Shapes relative to each plate's centre (= its centre of mass, which the ground truth reports).
    geometries = [Geometry("box", np.eye(4), plate_half), Geometry("box", _pose(ridge_offset), ridge_half)]
    return Body(
        spec.name,
        body,
        "cover",
        spec.color,
        {link: list(geometries) for link in range(-1, n - 1)},
        static=False,
        spec=spec,
    )

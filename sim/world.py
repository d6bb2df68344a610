"""``load_world``: a scenario becomes a private, headless pybullet world implementing ``World``.

Each :class:`SimWorld` owns its own ``DIRECT`` client (``physicsClientId`` on every call), so a test
or an evaluation worker can hold many worlds in one process. Physics runs at 240 Hz; one
:meth:`SimWorld.step` is one control period (0.05 s = 12 physics steps). The build settles the
scene (piles fall, covers drape) before time starts at 0. Seeds: one ``numpy`` seed sequence per
world, split into independent streams for the scene, the RF reader and the depth noise, so the same
seed gives the same world and RF errors do not depend on what is in the scene.
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.interfaces import CameraFrame, Place, TagEstimate
from rfgrasp_bt.viz.logger import NULL_LOGGER, RerunLogger

from .bodies import (
    Body,
    make_bin,
    make_cover,
    make_object,
    make_occluder,
    make_pedestal,
    make_table,
)
from .camera import SimCamera, intrinsics_for, render
from .rf import SimRFIDReader
from .robot import SimRobot
from .scenario import COLORS, DISTRACTOR_COLORS, ObjectSpec, PileSpec, ScenarioSpec, load_scenario
from .scene_log import SceneLogger
from .urdf import robot_urdf

__all__ = ["SimWorld", "GroundTruth", "load_world", "PHYSICS_HZ", "CONTROL_PERIOD"]

PHYSICS_HZ = 240
CONTROL_PERIOD = 0.05
SETTLE_TIME = 1.0  # s of physics before time starts
#: Lowest object centre above its start that counts as lifted (m).
LIFT_HEIGHT = 0.05
#: Body kinds the jaws may touch and hold: fingers on them are grasp contacts, not collisions.
_GRASPABLE = ("object", "cover")


def _in_jaws(contacts: Sequence[Any], robot: int, finger_links: set[int]) -> set[int]:
    """Bodies that every finger touches, among the robot's contact points."""
    touching: dict[int, set[int]] = {}
    for c in contacts:
        if c[3] in finger_links and c[2] != robot:
            touching.setdefault(c[2], set()).add(c[3])
    return {body for body, links in touching.items() if links == finger_links}


def _urdf_path() -> str:
    """The generated robot URDF, written once per process into the temp folder (content-addressed)."""
    text = robot_urdf()
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"rfgrasp_bt_ur5e_{digest}.urdf"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return str(path)


def _matrix(position: Any, quaternion: Any) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.array(p.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
    T[:3, 3] = position
    return T


def _quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) from a rotation matrix."""
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return float(x), float(y), float(z), float(w)


class GroundTruth:
    """What only evaluation and tests may read: true poses, tags, holds, collisions."""

    def __init__(self, world: SimWorld) -> None:
        self._w = world
        #: (time, robot link, other body) for every collision that began.
        self.collision_log: list[tuple[float, str, str]] = []
        #: (time, robot link, cover) for every touch of a soft cover by a link other than the fingers.
        self.cover_touch_log: list[tuple[float, str, str]] = []

    def object_pose(self, name: str) -> np.ndarray:
        body = self._w.bodies[name]
        pos, orn = p.getBasePositionAndOrientation(body.body_id, physicsClientId=self._w.client)
        # Base position is the centre of mass; report the body frame (bounding-box centre).
        T = _matrix(pos, orn)
        com = self._w.com_offsets.get(name)
        if com is not None:
            T[:3, 3] -= T[:3, :3] @ com
        return T

    def object_poses(self) -> dict[str, np.ndarray]:
        return {name: self.object_pose(name) for name, b in self._w.bodies.items() if b.kind == "object"}

    def object_of(self, epc: str) -> str:
        return self._w.tag_objects[epc]

    def tag_position(self, epc: str) -> np.ndarray:
        name = self._w.tag_objects[epc]
        offset = np.array([*self._w.specs[name].tag_offset, 1.0])
        return (self.object_pose(name) @ offset)[:3]

    def tag_positions(self) -> dict[str, np.ndarray]:
        return {epc: self.tag_position(epc) for epc in self._w.tag_objects}

    def held_objects(self) -> list[str]:
        """Bodies touched by both fingers (objects and covers)."""
        w = self._w
        contacts = p.getContactPoints(bodyA=w.robot.body_id, physicsClientId=w.client)
        return [w.body_names[b] for b in _in_jaws(contacts, w.robot.body_id, w.robot.finger_links) if b in w.body_names]

    def is_lifted(self, epc: str, height: float = LIFT_HEIGHT) -> bool:
        name = self._w.tag_objects[epc]
        raised = self.object_pose(name)[2, 3] - self._w.start_heights[name]
        return bool(raised >= height and name in self.held_objects())

    def in_place(self, epc: str, place_name: str) -> bool:
        name = self._w.tag_objects[epc]
        place = self._w.places()[place_name]
        return place.contains(self.object_pose(name)[:3, 3]) and name not in self.held_objects()

    def cover_poses(self) -> dict[str, list[np.ndarray]]:
        """World pose of the centre of every plate of every cover."""
        w = self._w
        out = {}
        for name, b in w.bodies.items():
            if b.kind != "cover":
                continue
            pos, orn = p.getBasePositionAndOrientation(b.body_id, physicsClientId=w.client)
            plates = [_matrix(pos, orn)]
            for link in range(p.getNumJoints(b.body_id, physicsClientId=w.client)):
                st = p.getLinkState(b.body_id, link, computeForwardKinematics=True, physicsClientId=w.client)
                plates.append(_matrix(st[0], st[1]))  # the plate's centre of mass = its centre
            out[name] = plates
        return out

    def visible_pixels(self, name: str) -> int:
        """Pixels of a body in the wrist camera's last frame."""
        seg = self._w.camera.last_segmentation
        if seg is None:
            return 0
        return int(np.count_nonzero((seg & ((1 << 24) - 1)) == self._w.bodies[name].body_id))


class SimWorld:
    """The simulated work cell; see the module docstring. Build it with :func:`load_world`."""

    def __init__(
        self,
        spec: ScenarioSpec,
        seed: int = 0,
        logger: RerunLogger = NULL_LOGGER,
        joint_speed_scale: float = 0.5,
        linear_speed: float = 0.15,
        camera_width: int | None = None,
        camera_height: int | None = None,
        depth_noise: float | None = None,
    ) -> None:
        self.spec = spec
        self.seed = seed
        self.logger = logger
        streams = np.random.SeedSequence(seed).spawn(3)
        self._scene_rng = np.random.default_rng(streams[0])
        rf_rng = np.random.default_rng(streams[1])
        camera_rng = np.random.default_rng(streams[2])

        self.client = p.connect(p.DIRECT)
        self._closed = False
        self._physics_dt = 1.0 / PHYSICS_HZ
        self._substeps = round(CONTROL_PERIOD * PHYSICS_HZ)
        self._time = 0.0
        c = self.client
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(self._physics_dt, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=60, deterministicOverlappingPairs=1, physicsClientId=c)

        self.bodies: dict[str, Body] = {}
        self.specs: dict[str, ObjectSpec] = {}
        self.com_offsets: dict[str, np.ndarray] = {}
        self.tag_objects: dict[str, str] = {}
        self.tag_attributes: dict[str, dict] = {}
        self._add(make_table(c))
        self._add(make_pedestal(c))
        floor = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        p.createMultiBody(0.0, floor, -1, [0, 0, -0.75], physicsClientId=c)

        base = WORKSPACE.base_pose()
        robot_id = p.loadURDF(
            _urdf_path(),
            base[:3, 3].tolist(),
            _quaternion(base[:3, :3]),
            useFixedBase=True,
            flags=p.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=c,
        )
        self.robot = SimRobot(
            c,
            robot_id,
            base,
            np.array(spec.start_joints),
            self._physics_dt,
            joint_speed_scale=joint_speed_scale,
            linear_speed=linear_speed,
        )
        for link in self.robot.finger_links:
            p.changeDynamics(robot_id, link, lateralFriction=1.2, spinningFriction=0.005, physicsClientId=c)

        for occluder in spec.occluders:
            self._add(make_occluder(c, occluder))
        for bin_spec in spec.bins:
            self._add(make_bin(c, bin_spec))
        for obj in spec.objects:
            self._add_object(obj, self._rest_position(obj), obj.yaw)
        for pile in spec.piles:
            self._drop_pile(pile)
        self._settle(SETTLE_TIME / 2)
        for cover in spec.covers:
            self._add(make_cover(c, cover, self._height_under(cover.position, cover.size, cover.yaw) + 0.01))
        self._settle(SETTLE_TIME if spec.covers else SETTLE_TIME / 2)
        self.body_names = {b.body_id: n for n, b in self.bodies.items()}
        self.ground_truth = GroundTruth(self)
        self.start_heights = {n: T[2, 3] for n, T in self.ground_truth.object_poses().items()}
        cam = spec.camera
        self._scene_log = SceneLogger(logger, self)
        self.camera = SimCamera(
            c,
            self.robot.camera_pose,
            lambda: self._time,
            camera_rng,
            width=camera_width or cam.width,
            height=camera_height or cam.height,
            hfov_deg=cam.hfov_deg,
            depth_noise=cam.depth_noise if depth_noise is None else depth_noise,
            on_capture=self._on_capture,
        )
        self.rfid = SimRFIDReader(
            spec.rf,
            rf_rng,
            self.tag_attributes,
            self.ground_truth.tag_positions,
            lambda: self._time,
            on_estimate=self._on_estimate,
        )
        self._travelled = 0.0
        self._last_tcp = self.robot.tool_pose()[:3, 3]
        self._contacts: set[tuple[int, int, int]] = set()
        self._collisions = 0
        self._cover_touches = 0
        self._scene_log.log_static()
        self._scene_log.log_dynamic()

    # Build helpers ---------------------------------------------------------------------------------

    def _add(self, body: Body) -> Body:
        self.bodies[body.name] = body
        return body

    def _add_object(self, spec: ObjectSpec, position: np.ndarray, yaw: float) -> None:
        self._add(make_object(self.client, spec, position, yaw))
        self.specs[spec.name] = spec
        if spec.shape == "prism":  # the wedge's centre of mass sits a sixth of its height below its box centre
            self.com_offsets[spec.name] = np.array([0.0, 0.0, -spec.size[2] / 6])
        if spec.epc:
            self.tag_objects[spec.epc] = spec.name
            self.tag_attributes[spec.epc] = dict(spec.attributes)

    def _support_height(self, x: float, y: float) -> float:
        for b in self.spec.bins:
            if abs(x - b.position[0]) < b.size[0] / 2 and abs(y - b.position[1]) < b.size[1] / 2:
                return b.wall
        return 0.0

    def _rest_position(self, spec: ObjectSpec) -> np.ndarray:
        x, y, z = spec.position
        if z is None:
            z = self._support_height(x, y) + spec.extents[2] / 2 + 0.001
        return np.array([x, y, z])

    def _drop_pile(self, pile: PileSpec) -> None:
        rng = self._scene_rng
        if pile.around is not None:
            center = self._rest_position(next(o for o in self.spec.objects if o.name == pile.around))[:2]
        else:
            assert pile.center is not None
            center = np.array(pile.center)
        support = self._support_height(float(center[0]), float(center[1]))
        for k in range(pile.count):
            shape = str(rng.choice(pile.shapes))
            lo, hi = pile.size_range
            if shape == "box":
                size: tuple[float, ...] = tuple(float(v) for v in rng.uniform(lo, hi, 3))
            elif shape == "cylinder":
                size = (float(rng.uniform(lo, hi)), float(rng.uniform(lo, hi)))
            else:
                size = (float(rng.uniform(lo, hi)), float(rng.uniform(lo, hi)), float(rng.uniform(lo, hi) * 0.8))
            color_name = str(rng.choice(DISTRACTOR_COLORS))
            if pile.around is not None:
                # Heaped on a target: the first item lands on top of it, the others ring it.
                ring = max(pile.count - 1, 1)
                angle = 2 * math.pi * k / ring + rng.uniform(-0.3, 0.3)
                r = 0.0 if k == 0 else pile.radius * rng.uniform(0.8, 1.2)
            else:
                angle, r = rng.uniform(0, 2 * math.pi), pile.radius * math.sqrt(rng.uniform())
            x = float(np.clip(center[0] + r * math.cos(angle), *WORKSPACE.x_range))
            y = float(np.clip(center[1] + r * math.sin(angle), *WORKSPACE.y_range))
            spec = ObjectSpec(
                name=f"{pile.name}_{k}",
                shape=shape,
                size=size,
                position=(x, y, None),
                yaw=float(rng.uniform(-math.pi, math.pi)),
                color=COLORS[color_name],
                color_name=color_name,
                mass=float(rng.uniform(0.05, 0.15)),
            )
            z = support + (0.09 if r == 0.0 and pile.around is not None else 0.04) + 0.06 * k
            self._add_object(spec, np.array([x, y, z]), spec.yaw)

    def _height_under(self, center: tuple[float, float], size: tuple[float, float], yaw: float) -> float:
        """Highest body top within a footprint (for dropping a cover onto what it covers)."""
        top = 0.0
        radius = 0.5 * math.hypot(*size)
        for b in self.bodies.values():
            if b.kind in ("table", "pedestal"):
                continue
            lo, hi = p.getAABB(b.body_id, physicsClientId=self.client)
            if math.hypot((lo[0] + hi[0]) / 2 - center[0], (lo[1] + hi[1]) / 2 - center[1]) < radius:
                top = max(top, hi[2])
        return top

    def _settle(self, duration: float) -> None:
        for _ in range(round(duration * PHYSICS_HZ)):
            self.robot.substep()
            p.stepSimulation(physicsClientId=self.client)

    # World protocol --------------------------------------------------------------------------------

    @property
    def control_period(self) -> float:
        return CONTROL_PERIOD

    @property
    def sim_time(self) -> float:
        return self._time

    def step(self) -> None:
        for _ in range(self._substeps):
            self.robot.substep()
            p.stepSimulation(physicsClientId=self.client)
            tcp = p.getLinkState(self.robot.body_id, self.robot.tcp_link, physicsClientId=self.client)[4]
            tcp = np.asarray(tcp)
            self._travelled += float(np.linalg.norm(tcp - self._last_tcp))
            self._last_tcp = tcp
        self._time += CONTROL_PERIOD
        self._count_collisions()
        self._scene_log.log_dynamic()

    def run_until_motion_done(self, timeout: float = 10.0) -> bool:
        """Step until the robot has settled (scripts and tests; skills tick instead)."""
        end = self._time + timeout
        while self._time < end:
            self.step()
            if self.robot.motion_done():
                return True
        return False

    def places(self) -> dict[str, Place]:
        out = {}
        for b in self.spec.bins:
            inner = np.array([b.size[0] / 2 - b.wall, b.size[1] / 2 - b.wall, (b.size[2] - b.wall) / 2])
            out[b.name] = Place(b.name, np.array([b.position[0], b.position[1], b.size[2]]), inner)
        a = self.spec.set_aside
        out[a.name] = Place(a.name, np.array([a.position[0], a.position[1], 0.12]), np.array([*a.size, 0.12]) / 2)
        return out

    def metrics(self) -> dict[str, float]:
        return {
            "travelled_distance": self._travelled,
            "collisions": float(self._collisions),
            "cover_touches": float(self._cover_touches),
            "sim_time": self._time,
            "gripper_closures": float(self.robot.gripper_closures),
        }

    def render_overhead(
        self, width: int = 320, height: int = 240, altitude: float = 1.5, include_robot: bool = True
    ) -> CameraFrame:
        """A fixed camera looking straight down at the table centre from ``altitude`` m.

        A training and inspection aid (for example for grasp-network heightmaps); the skills of a task
        use the wrist camera. Image up is the far table edge (+x), image right is -y; the whole table
        is in view. ``include_robot=False`` renders the robot transparent (its links still occlude
        nothing), as if the arm had been parked out of view.
        """
        T = np.eye(4)
        T[:3, :3] = np.column_stack([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
        T[:3, 3] = (0.0, 0.0, altitude)
        span = max(np.ptp(WORKSPACE.y_range), np.ptp(WORKSPACE.x_range) * width / height) + 0.05
        hfov = math.degrees(2 * math.atan(span / 2 / altitude))
        K = intrinsics_for(width, height, hfov)
        hidden = [] if include_robot else self._hide_robot()
        try:
            rgb, depth, _ = render(self.client, T, K, width, height, (0.1, altitude + 0.5))
        finally:
            for link, rgba in hidden:
                p.changeVisualShape(self.robot.body_id, link, rgbaColor=rgba, physicsClientId=self.client)
        return CameraFrame(rgb=rgb, depth=depth, intrinsics=K, T_world_camera=T, time=self._time)

    def render_view(self, T_world_camera: np.ndarray, include_robot: bool = True) -> CameraFrame:
        """What the wrist camera (its intrinsics and depth range) would see from ``T_world_camera``.

        For scene generation and inspection: whether a viewpoint sees the target, without moving the arm.
        """
        cam = self.camera
        hidden = [] if include_robot else self._hide_robot()
        try:
            rgb, depth, _ = render(self.client, T_world_camera, cam.intrinsics, cam.width, cam.height, cam.depth_range)
        finally:
            for link, rgba in hidden:
                p.changeVisualShape(self.robot.body_id, link, rgbaColor=rgba, physicsClientId=self.client)
        return CameraFrame(
            rgb=rgb,
            depth=depth,
            intrinsics=cam.intrinsics,
            T_world_camera=np.array(T_world_camera, dtype=float),
            depth_range=cam.depth_range,
            time=self._time,
        )

    def _hide_robot(self) -> list[tuple[int, list[float]]]:
        """Make every robot link transparent; returns the colours to restore."""
        colours = [
            (int(v[1]), list(v[7])) for v in p.getVisualShapeData(self.robot.body_id, physicsClientId=self.client)
        ]
        for link, _ in colours:
            p.changeVisualShape(self.robot.body_id, link, rgbaColor=[1, 1, 1, 0], physicsClientId=self.client)
        return colours

    def close(self) -> None:
        if not self._closed:
            p.disconnect(physicsClientId=self.client)
            self._closed = True

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # Internals -------------------------------------------------------------------------------------

    def _count_collisions(self) -> None:
        """Count contacts that began between a robot link and anything but what the jaws hold.

        Fingers on objects and covers are grasp contacts; so is any link touching the item both fingers hold
        (a carried cover's loose plates swing against the forearm: that is the load, not an obstacle). A soft
        cover touched by any other link is a cover touch, counted apart: a cloth yields where a box, a divider,
        an item or the table would stop a real arm.
        """
        r = self.robot
        contacts = p.getContactPoints(bodyA=r.body_id, physicsClientId=self.client)

        def kind(body: int) -> str:
            return self.bodies[self.body_names[body]].kind if body in self.body_names else "floor"

        held = {body for body in _in_jaws(contacts, r.body_id, r.finger_links) if kind(body) in _GRASPABLE}
        current: set[tuple[int, int, int]] = set()
        for c in contacts:
            other, link = c[2], c[3]
            if other == r.body_id or link == -1 or c[8] > 0.0 or other in held:
                continue
            if link in r.finger_links and kind(other) in _GRASPABLE:
                continue  # grasp contact
            current.add((link, other, c[4]))
        for key in current - self._contacts:
            link_name = next(n for n, i in r.link_index.items() if i == key[0])
            entry = (self._time, link_name, self.body_names.get(key[1], "floor"))
            if kind(key[1]) == "cover":
                self._cover_touches += 1
                self.ground_truth.cover_touch_log.append(entry)
            else:
                self._collisions += 1
                self.ground_truth.collision_log.append(entry)
        self._contacts = current

    def _on_capture(self, frame: CameraFrame) -> None:
        self._scene_log.log_frame(frame)

    def _on_estimate(self, estimate: TagEstimate) -> None:
        self._scene_log.log_tag(estimate)


def load_world(
    scenario: str | Path | dict, seed: int = 0, logger: RerunLogger = NULL_LOGGER, **options: Any
) -> SimWorld:
    """Build the world of a scenario (file path, bundled name, or dict); bad input raises ``InputError``.

    Options: ``joint_speed_scale`` (fraction of the UR5e joint speed limits, default 0.5),
    ``linear_speed`` (m/s of Cartesian motions, default 0.15), ``camera_width``, ``camera_height``,
    ``depth_noise`` (override the scenario's camera section).
    """
    return SimWorld(load_scenario(scenario), seed=seed, logger=logger, **options)

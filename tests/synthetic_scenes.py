"""Exact analytic RGB-D frames of boxes on the table, for perception tests with known ground truth.

A scene is the table top (the plane z = 0 over the workspace's x/y extent), the floor below it
(``floor_z``, unbounded; None for no floor) and axis-aligned boxes.
:func:`render` casts one ray per pixel (through the pixel centre, OpenCV pinhole convention: pixel
``(u, v)`` sits at image coordinate ``(u, v)``) and returns the nearest hit's depth along the optical
axis and its colour; rays that miss everything get depth 0 (no return), like a camera looking past
everything.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rfgrasp_bt.config import WORKSPACE, Workspace
from rfgrasp_bt.interfaces import CameraFrame

TABLE_COLOR = (150, 150, 150)
GREEN = (40, 200, 60)
RED = (200, 40, 40)


@dataclass(frozen=True)
class Box:
    low: tuple[float, float, float]
    high: tuple[float, float, float]
    color: tuple[int, int, int] = RED

    @classmethod
    def on_table(cls, center_xy: tuple[float, float], size: tuple[float, float, float], color=RED) -> Box:
        """A box of ``size`` standing on the table, centred at ``center_xy``."""
        x, y = center_xy
        sx, sy, sz = size
        return cls((x - sx / 2, y - sy / 2, 0.0), (x + sx / 2, y + sy / 2, sz), color)

    def contains(self, point: np.ndarray) -> bool:
        return bool(np.all(point >= np.array(self.low)) and np.all(point <= np.array(self.high)))

    def ray_entry(self, origin: np.ndarray, direction: np.ndarray) -> float:
        """Parameter t of the first intersection of ``origin + t * direction`` (inf on a miss)."""
        t = _slab(origin[None], direction[None], np.array(self.low), np.array(self.high))
        return float(t[0])


@dataclass(frozen=True)
class Scene:
    boxes: list[Box] = field(default_factory=list)
    workspace: Workspace = WORKSPACE
    table_color: tuple[int, int, int] = TABLE_COLOR
    floor_z: float | None = -0.75
    floor_color: tuple[int, int, int] = (90, 70, 50)


def intrinsics(width: int = 320, height: int = 240, horizontal_fov_deg: float = 69.0) -> np.ndarray:
    """Pinhole K with square pixels and the principal point at the image centre."""
    f = (width / 2) / np.tan(np.radians(horizontal_fov_deg) / 2)
    return np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Camera-to-world pose (OpenCV optical frame: z forward, x right, y down) looking at ``target``."""
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    if abs(np.dot(z, up)) > 0.999:  # looking straight along `up`: pick any perpendicular
        up = np.array([1.0, 0.0, 0.0])
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def _slab(origins: np.ndarray, directions: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Ray vs axis-aligned box (slab method): entry t >= 0 per ray, inf on a miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / directions
        t1 = (low - origins) * inv
        t2 = (high - origins) * inv
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (t_far >= np.maximum(t_near, 0.0)) & (t_far > 0)
    return np.where(hit, np.maximum(t_near, 0.0), np.inf)


def render(scene: Scene, T_world_camera: np.ndarray, K: np.ndarray, width: int, height: int) -> CameraFrame:
    """An exact CameraFrame of ``scene`` seen from ``T_world_camera``."""
    u, v = np.meshgrid(np.arange(width), np.arange(height))
    # Ray directions in the camera frame scaled so that their z component is 1: t is then the depth.
    cam_dirs = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, dtype=float)], -1)
    cam_dirs = cam_dirs.reshape(-1, 3)
    R, eye = T_world_camera[:3, :3], T_world_camera[:3, 3]
    dirs = cam_dirs @ R.T
    origins = np.broadcast_to(eye, dirs.shape)

    depth = np.full(len(dirs), np.inf)
    color = np.zeros((len(dirs), 3), dtype=np.uint8)
    ws = scene.workspace
    with np.errstate(divide="ignore", invalid="ignore"):
        t_table = np.where(dirs[:, 2] < 0, (ws.z_range[0] - eye[2]) / dirs[:, 2], np.inf)
    hit_point = eye + dirs * np.where(np.isfinite(t_table), t_table, 0.0)[:, None]
    on_table = (
        np.isfinite(t_table)
        & (hit_point[:, 0] >= ws.x_range[0])
        & (hit_point[:, 0] <= ws.x_range[1])
        & (hit_point[:, 1] >= ws.y_range[0])
        & (hit_point[:, 1] <= ws.y_range[1])
    )
    depth[on_table] = t_table[on_table]
    color[on_table] = scene.table_color
    if scene.floor_z is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            t_floor = np.where(dirs[:, 2] < 0, (scene.floor_z - eye[2]) / dirs[:, 2], np.inf)
        on_floor = ~on_table & np.isfinite(t_floor)
        depth[on_floor] = t_floor[on_floor]
        color[on_floor] = scene.floor_color
    for box in scene.boxes:
        t = _slab(origins, dirs, np.array(box.low), np.array(box.high))
        closer = t < depth
        depth[closer] = t[closer]
        color[closer] = box.color
    depth[~np.isfinite(depth)] = 0.0
    return CameraFrame(
        rgb=color.reshape(height, width, 3),
        depth=depth.reshape(height, width).astype(np.float32),
        intrinsics=np.asarray(K, dtype=np.float64),
        T_world_camera=np.asarray(T_world_camera, dtype=np.float64),
        depth_range=(0.05, 3.0),
    )


def view(scene: Scene, eye, target, width: int = 320, height: int = 240, fov_deg: float = 69.0) -> CameraFrame:
    """Shorthand: render ``scene`` from ``eye`` looking at ``target``."""
    return render(scene, look_at(eye, target), intrinsics(width, height, fov_deg), width, height)

"""Rendering RGB-D frames with pybullet's TinyRenderer (CPU, headless; no EGL needed).

Calibrated pinhole model: square pixels, principal point at the image centre (``(W-1)/2``,
``(H-1)/2`` in pixel-index coordinates), so a world point projects with ``K`` exactly as the
renderer draws it. Depth is converted from the OpenGL buffer to metric z along the optical axis;
returns outside the sensor range become 0 (invalid), as a RealSense D415 reports them. Optional
depth noise: ``N(0, (depth_noise * z^2)^2)``, the D415's quadratic growth.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pybullet as p

from rfgrasp_bt.interfaces import CameraFrame

__all__ = ["intrinsics_for", "render", "SimCamera", "GL_FROM_CV"]

#: OpenCV camera axes (x right, y down, z forward) to OpenGL (x right, y up, looking down -z).
GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])
NEAR, FAR = 0.02, 3.0


def intrinsics_for(width: int, height: int, hfov_deg: float) -> np.ndarray:
    f = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
    return np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])


def _projection(K: np.ndarray, width: int, height: int) -> list[float]:
    fx, fy = K[0, 0], K[1, 1]
    P = np.array(
        [
            [2 * fx / width, 0, 0, 0],
            [0, 2 * fy / height, 0, 0],
            [0, 0, -(FAR + NEAR) / (FAR - NEAR), -2 * FAR * NEAR / (FAR - NEAR)],
            [0, 0, -1, 0],
        ]
    )
    return P.T.flatten().tolist()  # column-major


def render(
    client: int,
    T_world_camera: np.ndarray,
    K: np.ndarray,
    width: int,
    height: int,
    depth_range: tuple[float, float] = (0.1, 2.0),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rgb uint8 HxWx3, metric depth float32 HxW with 0 = invalid, segmentation int32 HxW)."""
    view = np.linalg.inv(T_world_camera @ GL_FROM_CV)
    _, _, rgba, depth_buffer, seg = p.getCameraImage(
        width,
        height,
        viewMatrix=view.T.flatten().tolist(),
        projectionMatrix=_projection(K, width, height),
        renderer=p.ER_TINY_RENDERER,
        shadow=0,
        physicsClientId=client,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()
    buffer = np.asarray(depth_buffer, dtype=np.float64).reshape(height, width)
    z = FAR * NEAR / (FAR - (FAR - NEAR) * buffer)
    z[(z < depth_range[0]) | (z > depth_range[1]) | (buffer >= 1.0)] = 0.0
    return rgb, z.astype(np.float32), np.asarray(seg, dtype=np.int32).reshape(height, width)


class SimCamera:
    """The wrist camera (:class:`rfgrasp_bt.interfaces.Camera`): renders from the arm's current pose."""

    def __init__(
        self,
        client: int,
        pose: Callable[[], np.ndarray],
        clock: Callable[[], float],
        rng: np.random.Generator,
        width: int = 320,
        height: int = 240,
        hfov_deg: float = 65.0,
        depth_noise: float = 0.0,
        depth_range: tuple[float, float] = (0.1, 2.0),
        on_capture: Callable[[CameraFrame], None] | None = None,
    ) -> None:
        self._client = client
        self._pose = pose
        self._clock = clock
        self._rng = rng
        self.width, self.height = width, height
        self.depth_noise = depth_noise
        self.depth_range = depth_range
        self._K = intrinsics_for(width, height, hfov_deg)
        self._on_capture = on_capture
        #: Body id per pixel of the last frame (ground truth for tests and evaluation only).
        self.last_segmentation: np.ndarray | None = None

    @property
    def intrinsics(self) -> np.ndarray:
        return self._K.copy()

    @property
    def fov_deg(self) -> tuple[float, float]:
        """(horizontal, vertical) field of view in degrees."""
        f = self._K[0, 0]
        return (2 * math.degrees(math.atan(self.width / 2 / f)), 2 * math.degrees(math.atan(self.height / 2 / f)))

    def capture(self) -> CameraFrame:
        T = self._pose()
        rgb, depth, seg = render(self._client, T, self._K, self.width, self.height, self.depth_range)
        if self.depth_noise > 0:
            valid = depth > 0
            noise = self._rng.normal(0.0, 1.0, depth.shape) * self.depth_noise * depth.astype(np.float64) ** 2
            depth = np.where(valid, np.clip(depth + noise, self.depth_range[0], self.depth_range[1]), 0.0)
            depth = depth.astype(np.float32)
        self.last_segmentation = seg
        frame = CameraFrame(
            rgb=rgb,
            depth=depth,
            intrinsics=self._K.copy(),
            T_world_camera=T.copy(),
            depth_range=self.depth_range,
            time=self._clock(),
        )
        if self._on_capture is not None:
            self._on_capture(frame)
        return frame

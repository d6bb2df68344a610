"""The wrist camera: an Intel RealSense (D400) through pyrealsense2, as a :class:`~rfgrasp_bt.interfaces.Camera`.

The transport boundary is any pyrealsense2 object with ``wait_for_frames(timeout_ms)`` returning a
frameset: a started ``rs.pipeline`` on hardware (:func:`connect_realsense`), or an ``rs.syncer`` fed
by librealsense's ``rs.software_device`` in the tests. Depth is aligned to the colour stream with
``rs.align`` (so one pinhole model, the colour stream's intrinsics as the device reports them, serves
both), scaled by the device's depth units to metres. The frame's pose is the robot's
:meth:`~rfgrasp_bt.interfaces.Robot.camera_pose` at capture (skills capture while the arm is still).
A frame that does not arrive within ``timeout`` is a :class:`~rfgrasp_bt.interfaces.HardwareFault`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from rfgrasp_bt.interfaces import CameraFrame, HardwareFault

from .cell import CameraCell

__all__ = ["RealSenseCamera", "connect_realsense"]


def _rs() -> Any:
    try:
        import pyrealsense2 as rs
    except ImportError as exc:
        raise HardwareFault(f"pyrealsense2 is not installed ({exc}): pip install 'rfgrasp-bt[hw]'") from exc
    return rs


class RealSenseCamera:
    """Aligned RGB-D frames from a frameset source, posed by the arm's hand-eye calibration."""

    def __init__(
        self,
        frames: Any,
        depth_scale: float,
        camera_pose: Callable[[], np.ndarray],
        clock: Callable[[], float],
        timeout: float = 1.0,
        depth_range: tuple[float, float] = (0.1, 2.0),
    ) -> None:
        self._rs = _rs()
        self._frames = frames
        self._align = self._rs.align(self._rs.stream.color)
        self._scale = float(depth_scale)
        self._camera_pose = camera_pose
        self._clock = clock
        self._timeout_ms = int(timeout * 1000)
        self._depth_range = depth_range
        self._intrinsics: np.ndarray | None = None

    def _frameset(self) -> Any:
        try:
            return self._align.process(self._frames.wait_for_frames(self._timeout_ms))
        except RuntimeError as exc:  # librealsense: "Frame didn't arrive within ..."
            raise HardwareFault(f"RealSense: {exc}") from exc

    @staticmethod
    def _pinhole(profile: Any) -> np.ndarray:
        i = profile.as_video_stream_profile().get_intrinsics()
        return np.array([[i.fx, 0.0, i.ppx], [0.0, i.fy, i.ppy], [0.0, 0.0, 1.0]])

    @property
    def intrinsics(self) -> np.ndarray:
        if self._intrinsics is None:
            self._intrinsics = self._pinhole(self._frameset().get_color_frame().profile)
        return self._intrinsics

    def capture(self) -> CameraFrame:
        frameset = self._frameset()
        depth_frame, color_frame = frameset.get_depth_frame(), frameset.get_color_frame()
        if not depth_frame or not color_frame:
            raise HardwareFault("RealSense: a frameset without both depth and colour")
        self._intrinsics = self._pinhole(color_frame.profile)
        depth = np.asanyarray(depth_frame.get_data()).astype(np.float32) * self._scale
        near, far = self._depth_range
        depth[(depth < near) | (depth > far)] = 0.0
        return CameraFrame(
            rgb=np.ascontiguousarray(np.asanyarray(color_frame.get_data())[..., :3], dtype=np.uint8),
            depth=depth,
            intrinsics=self._intrinsics,
            T_world_camera=self._camera_pose(),
            depth_range=self._depth_range,
            time=self._clock(),
        )

    def close(self) -> None:
        stop = getattr(self._frames, "stop", None)
        if callable(stop):
            stop()


def connect_realsense(
    cell: CameraCell, camera_pose: Callable[[], np.ndarray], clock: Callable[[], float]
) -> RealSenseCamera:
    """Start a pipeline on the cell's camera (by serial): depth z16 and colour rgb8 at the cell's size."""
    rs = _rs()
    pipeline, config = rs.pipeline(), rs.config()
    if cell.serial:
        config.enable_device(cell.serial)
    config.enable_stream(rs.stream.depth, cell.width, cell.height, rs.format.z16, cell.fps)
    config.enable_stream(rs.stream.color, cell.width, cell.height, rs.format.rgb8, cell.fps)
    try:
        profile = pipeline.start(config)
    except RuntimeError as exc:
        raise HardwareFault(f"cannot start the RealSense {cell.serial or '(any)'}: {exc}") from exc
    scale = profile.get_device().first_depth_sensor().get_depth_scale()
    return RealSenseCamera(pipeline, scale, camera_pose, clock)

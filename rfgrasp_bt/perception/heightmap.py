"""Orthographic colour and height maps of the table, and the RF attention inputs of Sec. V.

Heightmaps are what VPG-style grasping networks see: every valid depth pixel is back-projected to
the world and dropped straight down onto a grid over the table (row = x index, col = y index, cell
``(r, c)`` centred at ``origin + (r + 0.5, c + 0.5) * resolution``).

Fusion rule: per frame, each cell takes the highest point that fell into it (and that point's
colour); holes between one frame's pixels (a pixel covers about 2 mm at 0.5 m for 320 x 240) take
the highest neighbour within ``fill_radius`` cells, which grows objects by at most that many cells
rather than inventing ramps. A cell a frame covered *replaces* what older frames said about it, so
the map follows the scene (an object the robot removed is gone from the first fresh view of its
footprint). Cells no frame has covered stay ``observed = False`` with height 0.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from rfgrasp_bt.config import WORKSPACE, Workspace
from rfgrasp_bt.interfaces import CameraFrame

__all__ = ["HeightMaps", "HeightMapFusion", "rf_crop", "rf_kernel", "without_spheres", "world_image"]

_HEIGHT_STEPS_PER_M = 100_000


@dataclass(frozen=True)
class HeightMaps:
    """Orthographic maps over the table; heights in metres above the table top."""

    color: np.ndarray  # (H, W, 3) uint8
    height: np.ndarray  # (H, W) float32
    observed: np.ndarray  # (H, W) bool
    origin: np.ndarray  # (2,) world x, y of the corner of cell (0, 0)
    resolution: float  # m per cell

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.height.shape[0]), int(self.height.shape[1]))

    def world_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """Integer (row, col) of the cell containing world point(s) ``xy`` (..., 2); not clipped."""
        xy = np.asarray(xy, dtype=np.float64)[..., :2]
        return np.floor((xy - self.origin) / self.resolution).astype(np.int64)

    def pixel_to_world(self, rc: np.ndarray) -> np.ndarray:
        """World (x, y) of cell centre(s) ``rc`` (..., 2), row/col possibly fractional."""
        rc = np.asarray(rc, dtype=np.float64)
        return self.origin + (rc + 0.5) * self.resolution

    def contains(self, rc: np.ndarray) -> np.ndarray:
        rc = np.asarray(rc)
        return np.all((rc >= 0) & (rc < np.array(self.shape)), axis=-1)

    def filled_from(self, other: HeightMaps) -> HeightMaps:
        """These maps with each cell no frame of theirs saw taken from ``other`` where ``other`` saw it (read at the
        cell's centre): a one-frame map completed by a fused one."""
        rows, cols = np.indices(self.shape)
        cells = other.world_to_pixel(self.pixel_to_world(np.stack([rows, cols], axis=-1)))
        inside = other.contains(cells)
        cells = np.where(inside[..., None], cells, 0)
        seen_there = inside & other.observed[cells[..., 0], cells[..., 1]]
        fill = ~self.observed & seen_there
        height, color = self.height.copy(), self.color.copy()
        height[fill] = other.height[cells[..., 0], cells[..., 1]][fill]
        color[fill] = other.color[cells[..., 0], cells[..., 1]][fill]
        return HeightMaps(color, height, self.observed | fill, self.origin, self.resolution)

    def highest_along(self, start_xy: np.ndarray, end_xy: np.ndarray, half_width: float) -> float:
        """The greatest mapped height in the corridor ``half_width`` either side of the segment start-end; for a
        point (start = end), in the disc of radius ``half_width`` about it.

        Cells outside the map count as empty. What a tool must clear to move level from start to end.
        """
        start, end = np.asarray(start_xy, dtype=float)[:2], np.asarray(end_xy, dtype=float)[:2]
        span = end - start
        length = float(np.linalg.norm(span))
        if length > 1e-9:
            w = np.linspace(-half_width, half_width, max(2, int(np.ceil(2 * half_width / self.resolution)) + 1))
            along = span / length
            across = np.array([-along[1], along[0]])
            t = np.linspace(0.0, length, max(2, int(np.ceil(length / self.resolution)) + 1))
            points = start + t[:, None, None] * along + w[None, :, None] * across
        else:
            points = start + _disc_offsets(float(half_width), float(self.resolution))
        cells = self.world_to_pixel(points.reshape(-1, 2))
        cells = cells[self.contains(cells)]
        return float(self.height[cells[:, 0], cells[:, 1]].max()) if len(cells) else 0.0

    def surface_distance(self, points: np.ndarray, reach: float) -> np.ndarray:
        """Distance (m) from each world point (N, 3) to what the map shows within ``reach`` of it (each cell a column
        from the table up to its height at the cell's centre; off the map, the table top), at most ``reach``.

        What a sphere must keep from a height map: a box top no frame saw stands, on a cautious map, as high as the
        free space seen above it, where the voxels' obstacle distance has nothing."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        offsets = _disc_offsets(float(reach), float(self.resolution))
        cells = self.world_to_pixel(points[:, None, :2] + offsets)  # (N, K, 2)
        inside = self.contains(cells)
        clipped = np.clip(cells, 0, np.array(self.shape) - 1)
        tops = np.where(inside, self.height[clipped[..., 0], clipped[..., 1]], 0.0)
        above = np.maximum(points[:, 2:3] - tops, 0.0)
        distance = np.sqrt(np.sum(offsets**2, axis=1) + above**2).min(axis=1)
        return np.minimum(distance, reach)


@functools.lru_cache(maxsize=64)
def _disc_offsets(radius: float, resolution: float) -> np.ndarray:
    """Offsets (N, 2) of a grid at ``resolution`` spacing, or finer, inside the disc of ``radius``: one set per
    radius the checks use, not one per call."""
    w = np.linspace(-radius, radius, max(2, int(np.ceil(2 * radius / resolution)) + 1))
    offsets = np.stack(np.meshgrid(w, w, indexing="ij"), axis=-1).reshape(-1, 2)
    disc = offsets[np.linalg.norm(offsets, axis=1) <= radius + 1e-12]
    disc.setflags(write=False)
    return disc


def world_image(frame: CameraFrame) -> tuple[np.ndarray, np.ndarray]:
    """World coordinates (H, W, 3) of every pixel, and the mask of pixels with a valid depth.

    Works on whole images with broadcasting (the ray of pixel (u, v) is R @ [(u-cx)/fx, (v-cy)/fy, 1]),
    which is several times faster than gathering the valid pixels first.
    """
    depth = np.asarray(frame.depth, dtype=np.float32)
    near, far = frame.depth_range
    valid = (depth > 0) & (depth >= near) & (depth <= far) & np.isfinite(depth)
    height, width = depth.shape
    K = np.asarray(frame.intrinsics, dtype=np.float64)
    T = np.asarray(frame.T_world_camera, dtype=np.float64)
    a = ((np.arange(width) - K[0, 2]) / K[0, 0]).astype(np.float32)[None, :]
    b = ((np.arange(height) - K[1, 2]) / K[1, 1]).astype(np.float32)[:, None]
    points = np.empty((height, width, 3), dtype=np.float32)
    for axis in range(3):
        r = T[axis, :3].astype(np.float32)
        points[..., axis] = depth * (r[0] * a + r[1] * b + r[2]) + np.float32(T[axis, 3])
    return points, valid


def without_spheres(frame: CameraFrame, spheres: np.ndarray) -> CameraFrame:
    """``frame`` with no return where a pixel's point falls inside one of ``spheres`` (S, 4: world centre,
    radius): self-filtering, with the arm's own spheres (:func:`~rfgrasp_bt.motion.links.own_body`).

    Each sphere is tested only over the pixels its bounding cube projects to (none for a sphere behind the
    camera): most of the arm is out of view.
    """
    spheres = np.asarray(spheres, dtype=np.float64).reshape(-1, 4)
    if not len(spheres):
        return frame
    points, valid = world_image(frame)
    inside = np.zeros(valid.shape, dtype=bool)
    height, width = valid.shape
    K, T = np.asarray(frame.intrinsics, dtype=np.float64), np.asarray(frame.T_world_camera, dtype=np.float64)
    in_camera = (spheres[:, :3] - T[:3, 3]) @ T[:3, :3]  # centres in the camera frame
    for (x, y, z), sphere in zip(in_camera, spheres, strict=True):
        centre, radius = sphere[:3], float(sphere[3])
        if z + radius <= 0.0:
            continue  # behind the camera
        window = (slice(0, height), slice(0, width))
        if z - radius > 1e-6:  # wholly in front: the pixels its bounding cube projects to
            depths = (z - radius, z + radius)
            us = [K[0, 2] + K[0, 0] * (x + dx) / d for dx in (-radius, radius) for d in depths]
            vs = [K[1, 2] + K[1, 1] * (y + dy) / d for dy in (-radius, radius) for d in depths]
            u0, u1 = max(int(np.floor(min(us))), 0), min(int(np.ceil(max(us))) + 1, width)
            v0, v1 = max(int(np.floor(min(vs))), 0), min(int(np.ceil(max(vs))) + 1, height)
            if u0 >= u1 or v0 >= v1:
                continue
            window = (slice(v0, v1), slice(u0, u1))
        offset = points[window] - centre.astype(np.float32)
        inside[window] |= np.einsum("hwi,hwi->hw", offset, offset) <= np.float32(radius) ** 2
    depth = np.where(valid & ~inside, frame.depth, np.float32(0.0)).astype(np.float32)
    return replace(frame, depth=depth)


class HeightMapFusion:
    """Accumulates heightmaps frame by frame (see the module docstring for the fusion rule)."""

    def __init__(self, workspace: Workspace = WORKSPACE, resolution: float = 0.002, fill_radius: int = 2) -> None:
        if resolution <= 0:
            raise ValueError(f"heightmap resolution must be positive, got {resolution}")
        self.workspace = workspace
        self.resolution = float(resolution)
        self.fill_radius = int(fill_radius)
        self.origin = np.array([workspace.x_range[0], workspace.y_range[0]], dtype=np.float64)
        size = np.array(workspace.size[:2])
        self.shape = tuple(int(n) for n in np.maximum(np.round(size / resolution), 1))
        self._height = np.zeros(self.shape, dtype=np.float32)
        self._color = np.zeros((*self.shape, 3), dtype=np.uint8)
        self._observed = np.zeros(self.shape, dtype=bool)

    def integrate(self, frame: CameraFrame) -> None:
        points, valid = world_image(frame)
        # Integer indices of the valid pixels, one channel at a time: numpy's boolean indexing of
        # (H, W, 3) arrays is several times slower than this.
        pixels = np.flatnonzero(valid)
        xyz, rgb = points.reshape(-1, 3), np.asarray(frame.rgb).reshape(-1, 3)
        inverse = np.float32(1.0 / self.resolution)
        rows = np.floor((xyz[pixels, 0] - np.float32(self.origin[0])) * inverse).astype(np.int32)
        cols = np.floor((xyz[pixels, 1] - np.float32(self.origin[1])) * inverse).astype(np.int32)
        heights = xyz[pixels, 2] - np.float32(self.workspace.z_range[0])
        # Points a little below the table top are depth noise on the table; far below is the floor.
        keep = (heights >= -0.01) & (heights <= np.float32(self.workspace.size[2]))
        keep &= (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])
        kept = np.flatnonzero(keep)
        if not len(kept):
            return
        rows, cols, pixels = rows[kept], cols[kept], pixels[kept]
        # One key per point orders by height (10 um steps) and carries the point's colour along, so a
        # single maximum gives each cell its highest point and that point's colour.
        keys = np.round(np.maximum(heights[kept], 0.0) * _HEIGHT_STEPS_PER_M).astype(np.int64) << 24
        for channel, shift in ((0, 16), (1, 8), (2, 0)):
            keys |= rgb[pixels, channel].astype(np.int64) << shift
        rc = np.array([[rows.min(), cols.min()], [rows.max(), cols.max()]])
        pad = self.fill_radius
        low = np.maximum(rc[0] - pad, 0)
        high = np.minimum(rc[1] + pad + 1, np.array(self.shape))
        window = np.full(tuple(high - low), -1, dtype=np.int64)
        np.maximum.at(window.reshape(-1), (rows - low[0]) * window.shape[1] + (cols - low[1]), keys)
        if pad > 0:
            # Holes between this frame's pixels take the highest neighbour within fill_radius cells.
            neighbours = ndimage.maximum_filter(window, size=2 * pad + 1, mode="constant", cval=-1)
            window = np.where(window >= 0, window, neighbours)
        seen = window >= 0
        target = (slice(low[0], high[0]), slice(low[1], high[1]))
        np.copyto(self._height[target], (window >> 24).astype(np.float32) / _HEIGHT_STEPS_PER_M, where=seen)
        color = self._color[target]
        for channel, shift in ((0, 16), (1, 8), (2, 0)):
            np.copyto(color[..., channel], ((window >> shift) & 255).astype(np.uint8), where=seen)
        self._observed[target] |= seen

    def maps(self) -> HeightMaps:
        return HeightMaps(
            color=self._color.copy(),
            height=self._height.copy(),
            observed=self._observed.copy(),
            origin=self.origin.copy(),
            resolution=self.resolution,
        )

    def reset(self) -> None:
        self._height.fill(0.0)
        self._color.fill(0)
        self._observed.fill(False)


def rf_crop(heightmaps: HeightMaps, center_xy: np.ndarray, size: float = 0.11) -> HeightMaps:
    """The square crop of side ``size`` (m) centred on the tag's cell (Sec. V, RF-based binary mask).

    The crop has an odd number of cells so the tag's cell is exactly the middle one; parts that
    fall off the table are padded with height 0, colour 0 and ``observed = False``.
    """
    n = max(int(round(size / heightmaps.resolution)), 1)
    n += 1 - n % 2
    half = n // 2
    centre = heightmaps.world_to_pixel(np.asarray(center_xy, dtype=np.float64)[:2])
    start = centre - half
    rows, cols = heightmaps.shape
    src_r = slice(max(start[0], 0), min(start[0] + n, rows))
    src_c = slice(max(start[1], 0), min(start[1] + n, cols))
    dst_r = slice(src_r.start - start[0], src_r.stop - start[0])
    dst_c = slice(src_c.start - start[1], src_c.stop - start[1])
    height = np.zeros((n, n), dtype=np.float32)
    color = np.zeros((n, n, 3), dtype=np.uint8)
    observed = np.zeros((n, n), dtype=bool)
    if src_r.stop > src_r.start and src_c.stop > src_c.start:
        height[dst_r, dst_c] = heightmaps.height[src_r, src_c]
        color[dst_r, dst_c] = heightmaps.color[src_r, src_c]
        observed[dst_r, dst_c] = heightmaps.observed[src_r, src_c]
    origin = heightmaps.origin + start * heightmaps.resolution
    return HeightMaps(color=color, height=height, observed=observed, origin=origin, resolution=heightmaps.resolution)


def rf_kernel(shape: tuple[int, int], center: np.ndarray, std: float | np.ndarray) -> np.ndarray:
    """A 2D Gaussian (peak 1, float32) at pixel ``center`` (row, col) with std in pixels (Sec. V, RF kernel).

    ``std`` is a scalar or per-axis (row, col); callers derive it from the tag estimate's covariance,
    ``tag.std[:2] / resolution`` (x along rows, y along columns), so a less certain tag spreads the
    network's attention wider. Stds below half a pixel are raised to it to keep the peak on a cell.
    """
    sigma = np.maximum(np.broadcast_to(np.asarray(std, dtype=np.float64), (2,)), 0.5)
    rows = (np.arange(shape[0]) - center[0]) / sigma[0]
    cols = (np.arange(shape[1]) - center[1]) / sigma[1]
    return np.exp(-0.5 * (rows[:, None] ** 2 + cols[None, :] ** 2)).astype(np.float32)

"""A dense numpy TSDF over the workspace box that keeps *unknown* apart from *free*.

Why numpy and not open3d: occlusion reasoning needs every voxel's state (unknown / free / occupied)
plus whether it lay *inside a frustum but hidden* (the shadow flag below) after every frame. Measured
with ``benchmarks/bench_perception.py --open3d`` on the 2-core machine, an open3d VoxelBlockGrid
pre-allocated over the workspace integrates a 320 x 240 frame in about 5 ms and returns its weights
in about 3 ms, against about 7 ms for this grid; but it has no shadow flags (they need this same
projection of every voxel centre anyway) and its hashed block layout would need remapping to a dense
array for labelling. ScalableTSDFVolume.integrate is broken in open3d 0.20 and UniformTSDFVolume is
a cube (2.5x the voxels). So: one dense numpy grid over the 0.8 x 1.2 x 0.3 m box (288k voxels at
1 cm) whose arrays *are* the state.

Update rule for one frame (projective TSDF, nearest pixel): every voxel centre is projected into the
image; where the pixel has a valid depth ``d`` and the voxel lies at depth ``z``, ``sdf = d - z``.

- ``sdf >= voxel_size / 2`` (the ray passed the voxel centre half a voxel or more in front of the
  measured surface, so the surface is not in this voxel): the voxel
  is *free now* and takes the new value outright (free-space carving), so an object the robot
  removed vanishes from the map with the first fresh frame instead of being averaged away over many.
- ``-trunc <= sdf < voxel_size / 2`` (at the surface or behind it): the usual weighted running
  average, the weight capped at ``max_weight``, so depth noise of a few mm does not flip the voxels
  that hold a surface.
- ``sdf < -trunc`` (behind the surface): not observed. Such voxels are flagged ``shadowed``: they lay
  inside a camera frustum but were hidden. Unknown-and-shadowed voxels are the occluded space;
  unknown voxels never inside any frustum are merely unexplored.

Voxel states: unknown = weight 0; occupied = observed with ``tsdf < 0`` (the voxel centre lies on or
behind a measured surface, within the truncation shell); free = observed otherwise. A surface is thus
always marked by the first voxel behind it, and the table top (the map's floor, z = 0, 5 mm below the
lowest voxel centres) is never an obstacle, even with a few mm of depth noise.
"""

from __future__ import annotations

import numpy as np

from rfgrasp_bt.config import WORKSPACE, Workspace
from rfgrasp_bt.interfaces import CameraFrame

__all__ = ["TSDFGrid"]


class TSDFGrid:
    """Dense TSDF over an axis-aligned box, indexed ``[ix, iy, iz]`` (x, y, z order)."""

    def __init__(
        self,
        workspace: Workspace = WORKSPACE,
        voxel_size: float = 0.01,
        truncation_voxels: float = 3.0,
        max_weight: float = 10.0,
    ) -> None:
        if voxel_size <= 0:
            raise ValueError(f"voxel_size must be positive, got {voxel_size}")
        self.workspace = workspace
        self.voxel_size = float(voxel_size)
        self.truncation = float(truncation_voxels * voxel_size)
        self.max_weight = float(max_weight)
        self.origin = np.array([workspace.x_range[0], workspace.y_range[0], workspace.z_range[0]])
        extent = np.array(workspace.size)
        self.shape: tuple[int, int, int] = tuple(int(n) for n in np.maximum(np.round(extent / voxel_size), 1))
        # Normalised TSDF in [-1, 1] (1 = free) and integration weight; weight 0 = never observed.
        self.tsdf = np.ones(self.shape, dtype=np.float32)
        self.weight = np.zeros(self.shape, dtype=np.float32)
        self.shadowed = np.zeros(self.shape, dtype=bool)
        #: Voxel-centre coordinates along x, y and z (1-D each).
        self.axes = [self.origin[i] + (np.arange(self.shape[i]) + 0.5) * voxel_size for i in range(3)]
        self.frames = 0

    # Geometry -----------------------------------------------------------------------------------

    def index_of(self, points: np.ndarray) -> np.ndarray:
        """Integer voxel indices (N, 3) of world points (not clipped to the grid)."""
        return np.floor((np.atleast_2d(points) - self.origin) / self.voxel_size).astype(np.int64)

    def centre_of(self, index: np.ndarray) -> np.ndarray:
        return self.origin + (np.asarray(index, dtype=np.float64) + 0.5) * self.voxel_size

    # State --------------------------------------------------------------------------------------

    @property
    def observed(self) -> np.ndarray:
        return self.weight > 0

    @property
    def unknown(self) -> np.ndarray:
        return self.weight == 0

    @property
    def occupied(self) -> np.ndarray:
        return (self.weight > 0) & (self.tsdf < 0)

    @property
    def free(self) -> np.ndarray:
        return (self.weight > 0) & (self.tsdf >= 0)

    @property
    def occluded(self) -> np.ndarray:
        """Unknown voxels that some frame's camera looked towards but could not see (hidden)."""
        return self.shadowed & (self.weight == 0)

    # Fusion -------------------------------------------------------------------------------------

    def integrate(self, frame: CameraFrame) -> None:
        """Fuse one depth frame (depth 0 or outside ``frame.depth_range`` = no measurement)."""
        depth = np.asarray(frame.depth, dtype=np.float32)
        near, far = frame.depth_range
        depth = np.where((depth >= near) & (depth <= far) & np.isfinite(depth), depth, np.float32(0.0))
        height, width = depth.shape
        K = np.asarray(frame.intrinsics, dtype=np.float64)
        T_cw = np.linalg.inv(np.asarray(frame.T_world_camera, dtype=np.float64))

        # Camera coordinates of every voxel centre as sums of per-axis terms (the grid is regular):
        # elementwise broadcasting, no BLAS call (its threads thrash on a busy 2-core machine).
        x_axis, y_axis, z_axis = (a.astype(np.float32) for a in self.axes)
        cam = []
        for row in T_cw[:3]:
            r = row.astype(np.float32)
            along_x = (r[0] * x_axis + r[3])[:, None, None]
            cam.append((along_x + (r[1] * y_axis)[None, :, None] + (r[2] * z_axis)[None, None, :]).reshape(-1))
        cam_x, cam_y, z = cam
        in_front = z > 1e-6
        z_safe = np.where(in_front, z, np.float32(1.0))
        # Nearest pixel: pixel (u, v) covers image coordinates [u - 0.5, u + 0.5).
        u = np.floor(cam_x * np.float32(K[0, 0]) / z_safe + np.float32(K[0, 2] + 0.5)).astype(np.int32)
        v = np.floor(cam_y * np.float32(K[1, 1]) / z_safe + np.float32(K[1, 2] + 0.5)).astype(np.int32)
        idx = np.flatnonzero(in_front & (u >= 0) & (u < width) & (v >= 0) & (v < height))
        measured = depth[v[idx], u[idx]]
        valid = measured > 0
        idx, measured = idx[valid], measured[valid]
        sdf = measured - z[idx]

        flat_tsdf = self.tsdf.reshape(-1)
        flat_weight = self.weight.reshape(-1)
        self.shadowed.reshape(-1)[idx[sdf < -self.truncation]] = True

        observation = np.minimum(sdf / self.truncation, 1.0)
        carve = sdf >= 0.5 * self.voxel_size
        carve_idx = idx[carve]
        flat_tsdf[carve_idx] = observation[carve]
        flat_weight[carve_idx] = np.minimum(flat_weight[carve_idx] + 1.0, self.max_weight)

        band = (sdf >= -self.truncation) & ~carve
        near_idx = idx[band]
        observation = observation[band]
        w = flat_weight[near_idx]
        flat_tsdf[near_idx] = (flat_tsdf[near_idx] * w + observation) / (w + 1.0)
        flat_weight[near_idx] = np.minimum(w + 1.0, self.max_weight)
        self.frames += 1

    def reset(self) -> None:
        self.tsdf.fill(1.0)
        self.weight.fill(0.0)
        self.shadowed.fill(False)
        self.frames = 0

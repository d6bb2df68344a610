"""The map servoing and grasping both read: TSDF, occluded regions, termination, heightmaps.

One :class:`WorkspaceMap` per run (``ctx.resource("workspace_map", WorkspaceMap)``). Every real
camera frame goes through :meth:`WorkspaceMap.integrate`; everything else is derived from the fused
state on demand and cached until the next frame.

Occluded space (what the paper's Gaussians stand for) is *unknown space a camera looked towards but
could not see*: voxels inside some frame's frustum that lay behind an observed surface by more than
the truncation distance (see ``tsdf``). Unknown space no frame ever looked at is unexplored, not
occluded: it produces frontiers but no Gaussian, so a fully observed empty table has no region even
though the air beyond the first view's frustum was never seen.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import rerun as rr
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from rfgrasp_bt.config import WORKSPACE, GraspingConfig, ServoingConfig, Workspace
from rfgrasp_bt.interfaces import CameraFrame
from rfgrasp_bt.perception.heightmap import HeightMapFusion, HeightMaps
from rfgrasp_bt.perception.regions import OccludedRegion, extract_regions, frontier_mask
from rfgrasp_bt.perception.tsdf import TSDFGrid
from rfgrasp_bt.viz.logger import RerunLogger

__all__ = ["WorkspaceMap", "TerminationResult", "CRITERION_TRACE", "CRITERION_VISIBILITY", "CRITERION_BOTH"]

CRITERION_TRACE = "trace"
CRITERION_VISIBILITY = "visible_fraction"
CRITERION_BOTH = "trace+visible_fraction"

_TARGET_COLOR = (230, 40, 40, 255)
_REGION_COLOR = (60, 130, 230, 255)


@dataclass(frozen=True)
class TerminationResult:
    """Equation (2): stop exploring when trace(Sigma^1) < rho_Sigma or the tag's vicinity is visible enough.

    ``criterion`` names what fired (:data:`CRITERION_TRACE`, :data:`CRITERION_VISIBILITY`,
    :data:`CRITERION_BOTH`) or is None while exploring. ``trace`` is inf when no occluded region
    lies near the tag (then only the visibility criterion can fire).
    """

    done: bool
    criterion: str | None
    trace: float
    visible_fraction: float


class WorkspaceMap:
    """Fused RGB-D map of the workspace box (default 0.8 x 1.2 x 0.3 m at 1 cm voxels)."""

    def __init__(
        self,
        workspace: Workspace = WORKSPACE,
        voxel_size: float = 0.01,
        truncation_voxels: float = 3.0,
        max_weight: float = 10.0,
        min_region_voxels: int = 27,
        heightmap_resolution: float = GraspingConfig.heightmap_resolution,
    ) -> None:
        self.workspace = workspace
        self.voxel_size = float(voxel_size)
        self.min_region_voxels = int(min_region_voxels)
        self.grid = TSDFGrid(workspace, voxel_size, truncation_voxels, max_weight)
        self.heights = HeightMapFusion(workspace, heightmap_resolution)
        self._cache: dict[str, object] = {}
        self._cell_columns: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def frames(self) -> int:
        """How many frames were fused."""
        return self.grid.frames

    # Fusion -------------------------------------------------------------------------------------

    def integrate(self, frame: CameraFrame) -> None:
        """Fuse one wrist-camera frame into the TSDF and the heightmaps.

        Mask the arm out first (:func:`~rfgrasp_bt.perception.heightmap.without_spheres`, as
        :meth:`SkillContext.capture <rfgrasp_bt.skill.SkillContext.capture>` does): links or fingers in view
        would become obstacles and cast occluded regions.
        """
        _check_frame(frame)
        self.grid.integrate(frame)
        self.heights.integrate(frame)
        self._cache.clear()

    def reset(self) -> None:
        self.grid.reset()
        self.heights.reset()
        self._cache.clear()

    def invalidate(self) -> None:
        """Drop the derived results (regions, frontiers, trees, maps) after editing ``grid`` directly."""
        self._cache.clear()

    # Occlusion ----------------------------------------------------------------------------------

    def occluded_regions(self, tag_position: np.ndarray | None = None) -> list[OccludedRegion]:
        """Occluded regions as Gaussians, largest first; the one containing/nearest the tag has ``is_target``."""
        key = "regions" if tag_position is None else f"regions:{np.asarray(tag_position, dtype=float).tobytes()!r}"
        if key not in self._cache:
            regions = extract_regions(
                self.grid.occluded, self.grid.origin, self.voxel_size, self.min_region_voxels, tag_position
            )
            self._cache[key] = regions
        return list(self._cache[key])  # type: ignore[arg-type]

    def target_region(self, tag_position: np.ndarray) -> OccludedRegion | None:
        return next((r for r in self.occluded_regions(tag_position) if r.is_target), None)

    def frontiers(self) -> np.ndarray:
        """World centres (K, 3) of unknown voxels next to free ones."""
        if "frontiers" not in self._cache:
            mask = frontier_mask(self.grid.unknown, self.grid.free)
            self._cache["frontiers"] = self.grid.centre_of(np.argwhere(mask))
        return np.array(self._cache["frontiers"])

    def visible_fraction(self, center: np.ndarray, extent: tuple[float, float, float] | np.ndarray) -> float:
        """Fraction of the voxels centred inside the box ``center +- extent / 2`` that a camera has seen.

        Only voxels inside the map count (the part of a vicinity box below the table top is not
        space anyone can see); a box entirely outside the map has fraction 0.
        """
        center = np.asarray(center, dtype=np.float64).reshape(3)
        half = np.asarray(extent, dtype=np.float64).reshape(3) / 2.0
        lo = np.ceil((center - half - self.grid.origin) / self.voxel_size - 0.5).astype(int)
        hi = np.floor((center + half - self.grid.origin) / self.voxel_size - 0.5).astype(int)
        lo = np.maximum(lo, 0)
        hi = np.minimum(hi, np.array(self.grid.shape) - 1)
        if np.any(hi < lo):
            return 0.0
        block = self.grid.weight[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1, lo[2] : hi[2] + 1]
        return float(np.count_nonzero(block) / block.size)

    def termination(self, tag_position: np.ndarray, config: ServoingConfig | None = None) -> TerminationResult:
        """Equation (2) at the tag estimate.

        Sigma^1 is the target region's covariance, but only if that region reaches into the tag's
        vicinity box (its nearest voxel within the vicinity's half-diagonal): a small region far
        away must not end exploration around a tag whose surroundings nobody has looked at.
        """
        config = config or ServoingConfig()
        tag = np.asarray(tag_position, dtype=np.float64).reshape(3)
        region = self.target_region(tag)
        reach = 0.5 * float(np.linalg.norm(config.vicinity))
        trace = region.trace if region is not None and region.distance_to_tag <= reach else float("inf")
        fraction = self.visible_fraction(tag, config.vicinity)
        by_trace = trace < config.rho_sigma
        by_visibility = fraction > config.rho_v
        if by_trace and by_visibility:
            criterion: str | None = CRITERION_BOTH
        elif by_trace:
            criterion = CRITERION_TRACE
        elif by_visibility:
            criterion = CRITERION_VISIBILITY
        else:
            criterion = None
        return TerminationResult(
            done=criterion is not None, criterion=criterion, trace=trace, visible_fraction=fraction
        )

    # Collision queries for the planner ----------------------------------------------------------

    def occupied_points(self) -> np.ndarray:
        """World centres (N, 3) of occupied voxels (observed surfaces and the shell behind them)."""
        if "occupied" not in self._cache:
            self._cache["occupied"] = self.grid.centre_of(np.argwhere(self.grid.occupied))
        return np.array(self._cache["occupied"])

    def obstacle_distance(self, points: np.ndarray, include_occluded: bool = False) -> np.ndarray:
        """Distance (m) from world points (N, 3) to the nearest obstacle voxel centre; inf with none.

        Obstacles are the occupied voxels, plus the occluded ones with ``include_occluded`` (the
        cautious choice: hidden space may hold anything). Exact for points anywhere, inside the map
        or not (a k-d tree over the obstacle voxel centres, rebuilt lazily after each frame).
        """
        key = f"tree:{include_occluded}"
        if key not in self._cache:
            obstacles = self.grid.occupied | self.grid.occluded if include_occluded else self.grid.occupied
            centres = self.grid.centre_of(np.argwhere(obstacles))
            self._cache[key] = cKDTree(centres) if len(centres) else None
        tree = self._cache[key]
        points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if tree is None:
            return np.full(len(points), np.inf)
        distance, _ = tree.query(points)  # type: ignore[attr-defined]
        return np.asarray(distance, dtype=np.float64)

    def possible_tops(self) -> np.ndarray:
        """Per voxel column (nx, ny): the highest z (m) something the map has seen may reach.

        The top of the column's highest occupied voxel, raised through the unknown voxels right above
        it: a wall seen only from the side, its top out of every frame, may go on up to where a camera
        saw free space. A column with nothing occupied holds the bottom of its lowest voxel a camera saw
        (0 where a frame saw the table; the map's top where no frame saw into it at all: a box hidden under
        a cover that was taken away, or out of every view so far, is no table). The height maps keep only
        points some camera saw, so they put such a wall lower than it is and an unseen box at 0.
        """
        if "possible_tops" not in self._cache:
            occupied, known = self.grid.occupied, ~self.grid.unknown
            nz = occupied.shape[2]
            levels = np.arange(nz)
            highest = np.where(occupied.any(axis=2), nz - 1 - np.argmax(occupied[:, :, ::-1], axis=2), -1)
            known_above = known & (levels[None, None, :] > highest[:, :, None])
            first_known = np.where(known_above.any(axis=2), np.argmax(known_above, axis=2), nz)
            self._cache["possible_tops"] = self.grid.origin[2] + first_known * self.voxel_size
        return np.array(self._cache["possible_tops"])

    def unseen_depth(self, points: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """How far (m) spheres at world points (N, 3) with ``radii`` (N,) reach below :meth:`possible_tops`: into
        space of their voxel columns that no frame has seen, where anything may stand. Negative: that far
        above it. The column under each sphere's centre and under four points of its rim count; outside the
        map, -inf (nothing is placed there)."""
        points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        radii = np.asarray(radii, dtype=np.float64)
        tops = self.possible_tops()
        rim = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        xy = points[:, None, :2] + rim[None] * radii[:, None, None]
        columns = np.floor((xy - self.grid.origin[:2]) / self.voxel_size).astype(np.int64)
        inside = np.all((columns >= 0) & (columns < np.array(tops.shape)), axis=2)
        clipped = np.minimum(np.maximum(columns, 0), np.array(tops.shape) - 1)
        highest = np.where(inside, tops[clipped[..., 0], clipped[..., 1]], -np.inf).max(axis=1)
        return highest - (points[:, 2] - radii)

    # Heightmaps ---------------------------------------------------------------------------------

    def heightmaps(self, resolution: float | None = None) -> HeightMaps:
        """Orthographic colour and height maps fused from all frames so far (shared until the next frame: read-only)."""
        if resolution is not None and not np.isclose(resolution, self.heights.resolution):
            raise ValueError(
                f"heightmaps are fused at {self.heights.resolution} m/px; "
                f"construct WorkspaceMap(heightmap_resolution={resolution}) for {resolution} m/px"
            )
        if "heightmaps" not in self._cache:
            self._cache["heightmaps"] = self.heights.maps()
        return self._cache["heightmaps"]  # type: ignore[return-value]

    def cautious_heightmaps(self) -> HeightMaps:
        """:meth:`heightmaps` with every cell raised to its voxel column's :meth:`possible_tops`.

        What a motion must clear, as opposed to what the grasp network sees: a wall whose top no frame
        saw stands as high as the free space a camera saw above it.
        """
        if "cautious_heightmaps" not in self._cache:
            maps = self.heightmaps()
            if self._cell_columns is None:  # both grids are fixed: which voxel column holds each cell, once
                rows, cols = np.indices(maps.shape)
                centres = maps.pixel_to_world(np.stack([rows, cols], axis=-1))
                columns = np.floor((centres - self.grid.origin[:2]) / self.voxel_size).astype(np.int64)
                columns = np.minimum(np.maximum(columns, 0), np.array(self.grid.shape[:2]) - 1)
                self._cell_columns = (columns[..., 0], columns[..., 1])
            tops = self.possible_tops()[self._cell_columns] - self.grid.origin[2]
            self._cache["cautious_heightmaps"] = replace(maps, height=np.maximum(maps.height, tops.astype(np.float32)))
        return self._cache["cautious_heightmaps"]  # type: ignore[return-value]

    def wall_heightmaps(self) -> HeightMaps:
        """:meth:`heightmaps` with the cells over a voxel column that holds something raised to its
        :meth:`possible_tops`; the others as seen.

        What the wrist, above the grasp, must clear: a box whose side a frame saw stands as high as the free space
        seen above it (its top may be out of every frame), while a column no frame saw into stays as the height map
        has it, not at the map's top: the table by the arm's base is out of most views, and the wrist passes over it.
        """
        if "wall_heightmaps" not in self._cache:
            maps = self.cautious_heightmaps()  # fills the cell-to-column table too
            assert self._cell_columns is not None
            walls = self.grid.occupied.any(axis=2)[self._cell_columns]
            self._cache["wall_heightmaps"] = replace(
                maps, height=np.where(walls, maps.height, self.heightmaps().height)
            )
        return self._cache["wall_heightmaps"]  # type: ignore[return-value]

    # Visualisation ------------------------------------------------------------------------------

    def log(
        self,
        logger: RerunLogger,
        tag_position: np.ndarray | None = None,
        config: ServoingConfig | None = None,
        max_unknown_points: int = 10000,
        unknown: bool = True,
        heightmaps: bool = True,
    ) -> None:
        """Log the map under ``perception/...`` (no-op when the logger is disabled).

        ``unknown`` and ``heightmaps`` can be left out (the run view does: its layout shows neither,
        and they are the bulk of a map update).
        """
        if not logger.enabled:
            return
        occupied = self.occupied_points()
        heights = occupied[:, 2] if len(occupied) else np.zeros(0)
        logger.log(
            "perception/surface", rr.Points3D(occupied, colors=_height_colors(heights), radii=self.voxel_size / 2)
        )
        occluded = _subsample(self.grid.centre_of(np.argwhere(self.grid.occluded)), max_unknown_points)
        logger.log("perception/occluded", rr.Points3D(occluded, colors=(150, 150, 150, 90), radii=self.voxel_size / 4))
        if unknown:
            unseen = _subsample(self.grid.centre_of(np.argwhere(self.grid.unknown)), max_unknown_points)
            logger.log("perception/unknown", rr.Points3D(unseen, colors=(120, 120, 160, 25), radii=self.voxel_size / 6))
        logger.log(
            "perception/frontiers", rr.Points3D(self.frontiers(), colors=(240, 200, 40), radii=self.voxel_size / 3)
        )

        regions = self.occluded_regions(tag_position)  # drawn as 1-sigma ellipsoids
        for entity, group in (
            ("perception/regions", [r for r in regions if not r.is_target]),
            ("perception/target_region", [r for r in regions if r.is_target]),
        ):
            logger.log(entity, _ellipsoids(group))
        if tag_position is not None:
            config = config or ServoingConfig()
            result = self.termination(tag_position, config)
            logger.log(
                "perception/vicinity",
                rr.Boxes3D(
                    centers=[np.asarray(tag_position, dtype=float)],
                    sizes=[config.vicinity],
                    labels=[f"visible {result.visible_fraction:.2f}"],
                    colors=[(40, 220, 90) if result.done else (230, 120, 40)],
                ),
            )
            if np.isfinite(result.trace):
                logger.log("perception/target_trace", rr.Scalars(result.trace))
            logger.log("perception/visible_fraction", rr.Scalars(result.visible_fraction))
        if heightmaps:
            maps = self.heightmaps()
            logger.log("perception/heightmap/color", rr.Image(maps.color))
            logger.log("perception/heightmap/height", rr.DepthImage(maps.height, meter=1.0))


def _ellipsoids(regions: list[OccludedRegion]) -> rr.Ellipsoids3D:
    """Regions as 1-sigma ellipsoids; the target's labelled with its trace (the others' labels would pile up)."""
    centers, half_sizes, quaternions = [], [], []
    for region in regions:
        eigenvalues, eigenvectors = np.linalg.eigh(region.covariance)
        if np.linalg.det(eigenvectors) < 0:
            eigenvectors[:, 0] *= -1
        centers.append(region.mean)
        half_sizes.append(np.sqrt(np.maximum(eigenvalues, 0.0)))
        quaternions.append(rr.Quaternion(xyzw=Rotation.from_matrix(eigenvectors).as_quat()))
    target = bool(regions) and regions[0].is_target
    return rr.Ellipsoids3D(
        centers=centers,
        half_sizes=half_sizes,
        quaternions=quaternions,
        colors=[_TARGET_COLOR if target else _REGION_COLOR] * len(regions),
        labels=[f"target region, trace {r.trace:.4f} m²" for r in regions] if target else None,
    )


def _check_frame(frame: CameraFrame) -> None:
    depth, rgb = np.asarray(frame.depth), np.asarray(frame.rgb)
    if depth.ndim != 2 or rgb.shape[:2] != depth.shape:
        raise ValueError(f"frame depth {depth.shape} must be (H, W) matching rgb {rgb.shape[:2]}")
    if np.shape(frame.intrinsics) != (3, 3) or np.shape(frame.T_world_camera) != (4, 4):
        raise ValueError(
            f"frame intrinsics {np.shape(frame.intrinsics)} must be (3, 3) and "
            f"T_world_camera {np.shape(frame.T_world_camera)} (4, 4)"
        )


def _subsample(points: np.ndarray, limit: int) -> np.ndarray:
    """Every k-th point, so that at most ``limit`` are logged."""
    return points[:: int(np.ceil(len(points) / limit))] if len(points) > limit else points


def _height_colors(z: np.ndarray) -> np.ndarray:
    """A blue-to-yellow ramp over 0-0.3 m, so stacked surfaces read apart."""
    t = np.clip(z / 0.3, 0.0, 1.0)[:, None]
    return (np.array([40, 60, 200]) * (1 - t) + np.array([250, 220, 40]) * t).astype(np.uint8)

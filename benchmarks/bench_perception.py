"""Perception timings (medians, wall and CPU): TSDF + heightmap integration per frame, region extraction, heightmaps,
the arm mask of each captured frame.

    .venv/bin/python benchmarks/bench_perception.py [--repeats 15] [--voxel 0.01] [--open3d] [--baseline-ref COMMIT]

Frames are exact synthetic renders (``tests/synthetic_scenes.py``) of three occluders on the table
from a wrist-camera-like pose, at 320 x 240 (the default) and 640 x 480. ``--open3d`` also times the
alternative the design notes weighed: an open3d VoxelBlockGrid pre-allocated over the workspace,
integration plus reading the per-voxel weights back (what occlusion reasoning needs).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import baseline  # noqa: E402
from synthetic_scenes import Box, Scene, view  # noqa: E402

from rfgrasp_bt.config import WORKSPACE  # noqa: E402
from rfgrasp_bt.interfaces import CameraFrame  # noqa: E402
from rfgrasp_bt.perception import WorkspaceMap  # noqa: E402

SCENE = Scene(
    [
        Box.on_table((0.05, -0.25), (0.06, 0.15, 0.15)),
        Box.on_table((0.05, 0.25), (0.06, 0.15, 0.15)),
        Box.on_table((0.20, 0.00), (0.20, 0.20, 0.08)),
    ]
)
POSES = [
    ((-0.30, 0.0, 0.55), (0.1, 0.0, 0.0)),
    ((0.0, -0.35, 0.50), (0.1, 0.0, 0.0)),
    ((0.0, 0.35, 0.50), (0.1, 0.0, 0.0)),
]


class Timing:
    """Median wall-clock and process-CPU milliseconds of repeated calls (:func:`baseline.median_seconds`)."""

    def __init__(self, fn: Callable[[], object], repeats: int) -> None:
        wall, cpu = baseline.median_seconds(fn, repeats)
        self.wall, self.cpu = 1000.0 * wall, 1000.0 * cpu

    def __str__(self) -> str:
        return f"{self.wall:7.1f} ms wall {self.cpu:7.1f} ms cpu"


def frames(width: int, height: int) -> list[CameraFrame]:
    return [view(SCENE, eye, target, width, height) for eye, target in POSES]


def resolution(width: int, height: int, voxel: float, repeats: int) -> dict[str, object]:
    """Every figure at one image size: ``{name: [wall ms, cpu ms]}``, the grid shape and the region count."""
    shots = frames(width, height)
    world_map = WorkspaceMap(voxel_size=voxel)
    counter = iter(range(10**9))

    def next_frame() -> CameraFrame:
        return shots[next(counter) % len(shots)]

    tag = np.array([0.15, 0.25, 0.03])

    def fresh(derived: Callable[[], object]) -> Callable[[], None]:
        def run() -> None:
            world_map.invalidate()
            derived()

        return run

    timings = {
        "tsdf": Timing(lambda: world_map.grid.integrate(next_frame()), repeats),
        "heights": Timing(lambda: world_map.heights.integrate(next_frame()), repeats),
        "both": Timing(lambda: world_map.integrate(next_frame()), repeats),
        "regions": Timing(fresh(lambda: world_map.occluded_regions(tag)), repeats),
        "termination": Timing(fresh(lambda: world_map.termination(tag)), repeats),
        "frontiers": Timing(fresh(world_map.frontiers), repeats),
        "heightmaps": Timing(fresh(world_map.heightmaps), repeats),
    }
    out: dict[str, object] = {name: [t.wall, t.cpu] for name, t in timings.items()}
    out["regions_found"] = len(world_map.occluded_regions(tag))
    out["grid"] = list(world_map.grid.shape)
    return out


_LINES = (
    ("tsdf", "TSDF integrate", "per frame"),
    ("heights", "heightmap integrate", "per frame"),
    ("both", "WorkspaceMap.integrate", "per frame (TSDF + heightmap)"),
    ("regions", "occluded regions (extract)", ""),
    ("termination", "termination (eq. 2)", "(re-extracts the regions)"),
    ("frontiers", "frontiers", ""),
    ("heightmaps", "heightmaps()", "(copy of the fused maps)"),
)


def bench_resolution(comparison: baseline.Comparison, width: int, height: int, voxel: float, repeats: int) -> None:
    runs = comparison.run("resolution", width, height, voxel, repeats)
    now, base = runs["now"], runs.get("base")

    def figure(wall: float, cpu: float, base_wall: float | None, base_cpu: float | None) -> str:
        wall_ratio, cpu_ratio = baseline.ratio(wall, base_wall), baseline.ratio(cpu, base_cpu)
        return f"{wall:7.1f} ms wall{wall_ratio:>8} {cpu:7.1f} ms cpu{cpu_ratio:>8}"

    def pair(result: dict | None, *keys: str) -> tuple[float | None, float | None]:
        if result is None:
            return None, None
        return sum(result[k][0] for k in keys), sum(result[k][1] for k in keys)

    print(f"{width}x{height} voxel {voxel * 100:.1f} cm grid {tuple(now['grid'])}:")
    for key, label, suffix in _LINES:
        if key == "regions":
            suffix = f"({now['regions_found']} regions)"
        print(f"  {label:27s} {figure(*pair(now, key), *pair(base, key))} {suffix}")
    for keys, label, target in (
        (("tsdf", "regions"), "TSDF + extract", 30),
        (("both", "regions"), "integrate + extract", 50),
    ):
        print(f"  {label:27s} {figure(*pair(now, *keys), *pair(base, *keys))} per frame (target < {target} ms)")
    if base is not None:
        print(
            "  baseline cpu ms: "
            + ", ".join(f"{key} {base[key][1]:.1f}" for key, _, _ in _LINES)
            + f"; {base['regions_found']} regions"
        )


def bench_open3d(width: int, height: int, voxel: float, repeats: int) -> None:
    import open3d as o3d
    import open3d.core as o3c

    shots = frames(width, height)
    block = 8
    size = np.array(WORKSPACE.size)
    origin = np.array([WORKSPACE.x_range[0], WORKSPACE.y_range[0], WORKSPACE.z_range[0]])
    counts = np.ceil(size / (voxel * block)).astype(int)
    first = np.floor(origin / (voxel * block)).astype(int)
    coords = np.stack(np.meshgrid(*[first[i] + np.arange(counts[i]) for i in range(3)], indexing="ij"), -1)
    blocks = o3c.Tensor(coords.reshape(-1, 3).astype(np.int32))
    grid = o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight"),
        attr_dtypes=(o3c.float32, o3c.float32),
        attr_channels=((1), (1)),
        voxel_size=voxel,
        block_resolution=block,
        block_count=int(len(blocks) * 1.2),
        device=o3c.Device("CPU:0"),
    )
    counter = iter(range(10**9))

    def integrate() -> None:
        frame = shots[next(counter) % len(shots)]
        depth = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(frame.depth)))
        K = o3c.Tensor(frame.intrinsics)
        T = o3c.Tensor(frame.extrinsic)
        grid.integrate(blocks, depth, K, T, 1.0, 3.0, 3.0)

    def read_back() -> None:
        grid.voxel_coordinates_and_flattened_indices()
        grid.attribute("weight").numpy()

    print(f"open3d VoxelBlockGrid {width}x{height}, {len(blocks)} blocks pre-allocated:")
    print(f"  integrate                   {Timing(integrate, repeats)} per frame")
    print(f"  read voxel weights back     {Timing(read_back, repeats)}")


def bench_self_filter(width: int, height: int, repeats: int) -> None:
    """``SkillContext.capture``'s mask: the arm's 15 collision spheres (grown by the filter's margin) out of a frame."""
    from types import SimpleNamespace

    from rfgrasp_bt.motion.links import own_body
    from rfgrasp_bt.perception.heightmap import without_spheres

    shot = frames(width, height)[0]
    arm_at = SimpleNamespace(joint_positions=lambda: np.array([0.0, -1.8, 1.6, -1.4, -1.5708, 0.0]))
    grown = own_body(arm_at)  # type: ignore[arg-type]
    print(f"  {'arm mask (self-filter)':27s} {Timing(lambda: without_spheres(shot, grown), repeats)} per frame")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--voxel", type=float, default=0.01)
    parser.add_argument("--open3d", action="store_true", help="also time open3d's VoxelBlockGrid")
    baseline.add_arguments(parser)
    args = parser.parse_args()
    if args.baseline_worker:
        baseline.serve({"resolution": resolution})
        return
    with baseline.Comparison(__file__, args.baseline_ref) as comparison:
        for width, height in [(320, 240), (640, 480)]:
            bench_resolution(comparison, width, height, args.voxel, args.repeats)
            bench_self_filter(width, height, args.repeats)
            if args.open3d:
                bench_open3d(width, height, args.voxel, args.repeats)


if __name__ == "__main__":
    main()

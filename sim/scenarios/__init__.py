"""Bundled scenario files (``*.yaml`` in this folder) and the seeded generators of the paper's grid.

:func:`generate` builds a scenario dict for M occluders and N distractors, (M, N) in the paper's
grid (0, 5), (1, 1), (2, 5), (3, 10), (4, 13), (5, 15) (any other pair works too).

``start="hidden"`` (the default, the ``paper`` suite) follows Sec. VI of the paper: a random start pose
per seed, the target out of sight from it, see :mod:`.search`.

``start="fixed"`` is the easier, older layout (the ``paper_fixed_start`` suite): every trial starts from
``DEFAULT_START_JOINTS`` and the scene is built around that view. Occluders are tall
static boxes or dividers placed inside the wrist camera's view from the start pose, so at least one
occluded region is visible at the start (for M >= 1). The green, tagged target is placed behind the
first occluder as seen from the start camera: ``"full"`` keeps it entirely in the occluder's
shadow (and heaps a few distractors around it), ``"partial"`` lets part of it stick out so the colour
baseline can see green. Visibility is checked with an exact ray/box test against the occluders
before the placement is accepted. The same arguments give the same dict.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.kinematics import camera_pose

from ..camera import intrinsics_for
from ..scenario import DEFAULT_START_JOINTS, SHAPES
from .search import NoScene, free_spot, loose_distractors, random_block

__all__ = ["PAPER_GRID", "TARGET_EPC", "START_KINDS", "generate", "generate_stress", "bundled", "SCENARIO_DIR"]

SCENARIO_DIR = Path(__file__).parent
PAPER_GRID: tuple[tuple[int, int], ...] = ((0, 5), (1, 1), (2, 5), (3, 10), (4, 13), (5, 15))
TARGET_EPC = "E200-0000-0001"
START_KINDS = ("hidden", "fixed")
_REACH_X = (-0.30, 0.36)
_REACH_Y = (-0.50, 0.50)


def bundled() -> dict[str, Path]:
    """The shipped scenario files by name."""
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.yaml"))}


def _segment_hits_box(a: np.ndarray, b: np.ndarray, center: np.ndarray, half: np.ndarray, yaw: float) -> bool:
    """Whether the segment a->b passes through a yawed box (slab test in the box frame)."""
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> box
    pa, pb = R @ (a - center), R @ (b - center)
    d = pb - pa
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-12:
            if abs(pa[k]) > half[k]:
                return False
            continue
        ta, tb = (-half[k] - pa[k]) / d[k], (half[k] - pa[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        if t0 > t1:
            return False
    return True


def _surface_samples(center: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Points on the top and side faces of an axis-aligned box footprint (what a camera could see)."""
    hx, hy, hz = size / 2
    g = np.linspace(-0.9, 0.9, 5)
    top = [(x * hx, y * hy, hz) for x in g for y in g]
    sides = [(sx * hx, y * hy, z * hz) for sx in (-1, 1) for y in g for z in g]
    sides += [(x * hx, sy * hy, z * hz) for sy in (-1, 1) for x in g for z in g]
    return center + np.array(top + sides)


def _hidden_fraction(eye: np.ndarray, points: np.ndarray, occluders: list[dict[str, Any]]) -> float:
    hidden = 0
    for pt in points:
        # Only points facing the camera can be seen at all: the far faces are hidden by the object itself.
        for o in occluders:
            center = np.array([*o["position"], o["size"][2] / 2])
            if _segment_hits_box(eye, pt, center, np.array(o["size"]) / 2, math.radians(o["yaw_deg"])):
                hidden += 1
                break
    return hidden / len(points)


def _in_view(point: np.ndarray, T_world_camera: np.ndarray, K: np.ndarray, width: int, height: int) -> bool:
    pc = np.linalg.inv(T_world_camera) @ np.array([*point, 1.0])
    if pc[2] <= 0.15:
        return False
    u, v = (K @ pc[:3])[:2] / pc[2]
    return 0.08 * width <= u <= 0.92 * width and 0.08 * height <= v <= 0.92 * height


def generate(
    occlusions: int = 1,
    distractors: int = 1,
    seed: int = 0,
    target_occlusion: str = "partial",
    max_tries: int = 400,
    start: str = "hidden",
) -> dict[str, Any]:
    """A scenario dict (the YAML schema) for the paper's grid; see the module docstring."""
    if start not in START_KINDS:
        raise ValueError(f"start must be one of {', '.join(START_KINDS)}, got {start!r}")
    if start == "hidden":
        if target_occlusion != "partial":
            raise ValueError("start='hidden' places a partially occluded target (the baseline must be able to see it)")
        return _hidden(occlusions, distractors, seed)
    if target_occlusion not in ("partial", "full"):
        raise ValueError(f"target_occlusion must be 'partial' or 'full', got {target_occlusion!r}")
    if occlusions < 0 or distractors < 0:
        raise ValueError("occlusions and distractors must be >= 0")
    if target_occlusion == "full" and occlusions == 0:
        raise ValueError("a fully occluded target needs at least one occluder")
    rng = np.random.default_rng(np.random.SeedSequence([seed, occlusions, distractors, target_occlusion == "full"]))
    # A layout can paint itself into a corner (no free spot left for the target): draw a new one.
    for _ in range(50):
        try:
            return _layout(rng, occlusions, distractors, seed, target_occlusion, max_tries)
        except NoScene:
            continue
    raise RuntimeError(f"no layout found for {occlusions} occluders, {distractors} distractors (seed {seed})")


def _hidden(occlusions: int, distractors: int, seed: int) -> dict[str, Any]:
    from ..world import load_world
    from .search import SceneProfile, hidden_target_scene

    if occlusions < 0 or distractors < 0:
        raise ValueError("occlusions and distractors must be >= 0")
    rng = np.random.default_rng(np.random.SeedSequence([seed, occlusions, distractors, 2]))
    scene = hidden_target_scene(rng, SceneProfile(occlusions, distractors), seed, lambda d, s: load_world(d, seed=s))
    return {
        "name": f"search_M{occlusions}_N{distractors}_s{seed}",
        "description": f"Generated (Sec. VI): {occlusions} occluders, {distractors} distractors, target out of "
        "sight from a random start pose.",
        **scene,
    }


def generate_stress(kind: str, seed: int = 0) -> dict[str, Any]:
    """One scene of the ``stress`` suite for a task kind (see :mod:`.stress`)."""
    from ..world import load_world
    from .stress import stress_scene

    return stress_scene(kind, seed, lambda d, s: load_world(d, seed=s))


def _layout(
    rng: np.random.Generator, occlusions: int, distractors: int, seed: int, target_occlusion: str, max_tries: int
) -> dict[str, Any]:
    start = list(DEFAULT_START_JOINTS)
    T_cam = camera_pose(np.array(start), WORKSPACE.base_pose())
    eye = T_cam[:3, 3]
    K = intrinsics_for(320, 240, 65.0)
    taken: list[tuple[np.ndarray, float]] = []

    occluders: list[dict[str, Any]] = []
    # Smaller occluders when there are many, so five fit on the table with room to reach around them.
    scale = 1.0 if occlusions <= 2 else 0.8
    for i in range(occlusions):
        for attempt in range(max_tries):
            if i == 0:  # the target's occluder: in the middle of the start view, with table behind it
                xy = np.array([rng.uniform(0.08, 0.2), rng.uniform(-0.12, 0.12)])
            else:
                xy = np.array([rng.uniform(-0.25, 0.28), rng.uniform(-0.45, 0.45)])
            kind = "box" if i == 0 or rng.random() < 0.6 else "divider"
            depth = float(rng.uniform(0.08, 0.12)) * scale if kind == "box" else 0.02
            width = float(rng.uniform(0.16, 0.22)) * scale
            height = float(rng.uniform(0.18, 0.24))
            radius = 0.5 * math.hypot(depth, width)
            # Every occluder prefers the start view; after many misses, anywhere reachable will do.
            visible = _in_view(np.array([xy[0], xy[1], height]), T_cam, K, 320, 240) or (
                i > 0 and attempt > max_tries // 2
            )
            if free_spot(xy, radius, taken) and visible:
                view_dir = xy - eye[:2]
                yaw = math.degrees(math.atan2(view_dir[1], view_dir[0]))
                occluders.append(
                    {
                        "name": f"occluder_{i}",
                        "kind": kind,
                        "size": [round(depth, 3), round(width, 3), round(height, 3)],
                        "position": [round(float(xy[0]), 3), round(float(xy[1]), 3)],
                        "yaw_deg": round(yaw, 2),
                    }
                )
                taken.append((xy, radius))
                break
        else:
            raise NoScene("no room left for the next body")

    target_shape = str(rng.choice(SHAPES))
    target_size = random_block(rng, target_shape)
    extents = np.array(
        [target_size[0], target_size[0], target_size[1]] if target_shape == "cylinder" else target_size, dtype=float
    )
    target_xy = None
    for _ in range(max_tries):
        if occluders:
            o = occluders[0]
            c, s = math.cos(math.radians(o["yaw_deg"])), math.sin(math.radians(o["yaw_deg"]))
            forward, side = np.array([c, s]), np.array([-s, c])
            behind = o["size"][0] / 2 + max(extents[:2]) / 2 + rng.uniform(0.01, 0.03)
            if target_occlusion == "full":
                lateral = rng.uniform(-0.25, 0.25) * (o["size"][1] / 2 - extents[1])
            else:
                lateral = rng.choice([-1.0, 1.0]) * (o["size"][1] / 2 + rng.uniform(-0.3, 1.5) * extents[1])
            xy = np.array(o["position"]) + forward * behind + side * lateral
        else:
            xy = np.array([rng.uniform(0.05, 0.3), rng.uniform(-0.25, 0.25)])
        if not (_REACH_X[0] <= xy[0] <= _REACH_X[1] and _REACH_Y[0] <= xy[1] <= _REACH_Y[1]):
            continue
        radius = 0.5 * math.hypot(*extents[:2])
        if not all(np.linalg.norm(xy - other) >= r + radius + 0.005 for other, r in taken[1:]):
            continue
        hidden = _hidden_fraction(eye, _surface_samples(np.array([*xy, extents[2] / 2]), extents), occluders)
        if occluders and target_occlusion == "full" and hidden < 1.0:
            continue
        if occluders and target_occlusion == "partial" and not 0.25 <= hidden <= 0.7:
            continue
        target_xy = xy
        taken.append((xy, radius))
        break
    if target_xy is None:
        raise NoScene("no room left for the next body")

    objects: list[dict[str, Any]] = [
        {
            "name": "target",
            "shape": target_shape,
            "size": target_size,
            "position": [round(float(target_xy[0]), 3), round(float(target_xy[1]), 3)],
            "yaw_deg": 0.0 if not occluders else occluders[0]["yaw_deg"],
            "color": "green",
            "tag": {"epc": TARGET_EPC, "attributes": {"category": "target", "size": "small"}},
        }
    ]
    piles: list[dict[str, Any]] = []
    loose = distractors
    if target_occlusion == "full" and distractors >= 2:
        heaped = min(3, distractors)
        piles.append({"name": "pile_target", "around": "target", "count": heaped, "radius": 0.05})
        loose -= heaped
    objects += loose_distractors(rng, loose, taken, max_tries)
    return {
        "name": f"grid_M{occlusions}_N{distractors}_{target_occlusion}_s{seed}",
        "description": f"Generated: {occlusions} occluders, {distractors} distractors, {target_occlusion} occlusion.",
        "robot": {"start_joints": start},
        "targets": [TARGET_EPC],
        "objects": objects,
        "occluders": occluders,
        "piles": piles,
        "bins": [],
    }

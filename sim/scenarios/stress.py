"""The ``stress`` scenes: a much wider distribution than the paper's grid, one seed per scene.

Each task kind gets scenes of its own shape; everything else is drawn per seed:

- ``single_target``: 0-6 occluders (boxes and dividers, 0.6-1.3x the paper's size, any yaw), the
  target beside one of them or anywhere, 0-15 distractors loose and in piles, a pile on the target
  in about a third of the scenes;
- ``soft_cover``: the target (and sometimes a distractor) under a soft cover of random size and yaw,
  0-3 occluders, loose distractors;
- ``multi_pile``: 2-3 open boxes each holding a heap, the target buried in one, 1-4 occluders;
- ``prioritized_sorting``: 2-4 tagged items of the class to sort (one may sit beside a tall box),
  1-3 tagged items of another class, untagged distractors, a bin on the table, 0-3 occluders.

Every scene starts from its own random pose over the reachable hemisphere (the target may or may not
be in view) and draws its RF reader: range noise 0.5-3 cm, up to 30 % missed reads, up to 15 % missed
antennas, up to 20 % multipath outliers. The same (kind, seed) gives the same dict; the world must be
built with the same seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.perception import count_green_pixels

from ..scenario import DISTRACTOR_COLORS, SHAPES
from .search import (
    REACH_X,
    REACH_Y,
    TARGET_EPC,
    NoScene,
    SceneProfile,
    block_extents,
    layout,
    random_block,
    robot_clear,
    start_pose,
)

__all__ = ["STRESS_KINDS", "stress_scene"]

STRESS_KINDS = ("single_target", "soft_cover", "multi_pile", "prioritized_sorting")
_SET_ASIDE = (np.array([-0.30, 0.45]), 0.16)
_BIN_SIZE = [0.24, 0.24, 0.10]
#: A cover's flat footprint keeps this far (m) from the robot's pedestal: a cover that reached over it draped
#: round the shoulder, which then touched it all run long (stress soft_cover seed 277: 15 of its 18 contacts).
_COVER_BASE_CLEARANCE = 0.06


def _rf(rng: np.random.Generator) -> dict[str, float]:
    return {
        "range_noise": round(float(rng.uniform(0.005, 0.03)), 4),
        "read_miss_rate": round(float(rng.uniform(0.0, 0.3)), 3),
        "antenna_miss_rate": round(float(rng.uniform(0.0, 0.15)), 3),
        "outlier_rate": round(float(rng.uniform(0.0, 0.2)), 3),
    }


def _profile(rng: np.random.Generator, occlusions: tuple[int, int], distractors: tuple[int, int]) -> SceneProfile:
    return SceneProfile(
        occlusions=int(rng.integers(occlusions[0], occlusions[1] + 1)),
        distractors=int(rng.integers(distractors[0], distractors[1] + 1)),
        divider_share=0.4,
        pile_on_target=0.35,
        piled_share=float(rng.uniform(0.2, 0.8)),
        occluder_scale=(0.6, 1.3),
        target_beside_occluder=0.7,
    )


def _free_xy(rng: np.random.Generator, scene: dict[str, Any], radius: float, tries: int = 300) -> np.ndarray:
    """A table spot ``radius`` clear of every body the scene lists so far, the base and the set-aside area."""
    taken = [(np.array(_SET_ASIDE[0]), _SET_ASIDE[1])]
    for o in scene["occluders"]:
        taken.append((np.array(o["position"]), 0.5 * math.hypot(*o["size"][:2])))
    for o in scene["objects"]:
        taken.append((np.array(o["position"]), 0.5 * math.hypot(*block_extents(o["shape"], o["size"])[:2])))
    for pile in scene["piles"]:
        if "center" in pile:
            taken.append((np.array(pile["center"]), pile.get("radius", 0.07) + 0.03))
    for b in scene["bins"]:
        taken.append((np.array(b["position"]), 0.5 * math.hypot(*b["size"][:2])))
    for _ in range(tries):
        xy = np.array([rng.uniform(*REACH_X), rng.uniform(*REACH_Y)])
        if np.linalg.norm(xy - np.array([-0.10, 0.0])) < 0.17 + radius:
            continue
        if all(np.linalg.norm(xy - c) >= r + radius + 0.02 for c, r in taken):
            return xy
    raise NoScene("no free spot")


def _distance_to_rectangle(point: np.ndarray, centre: np.ndarray, size: list[float], yaw: float) -> float:
    """Distance (m, in the table plane) from ``point`` to a rectangle of ``size`` at ``centre`` turned by ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = point - centre
    local = np.array([c * dx + s * dy, -s * dx + c * dy])
    return float(np.linalg.norm(np.maximum(np.abs(local) - 0.5 * np.array(size), 0.0)))


def _xy(v: np.ndarray) -> list[float]:
    return [round(float(v[0]), 3), round(float(v[1]), 3)]


def _single_target(rng: np.random.Generator) -> dict[str, Any]:
    return layout(rng, _profile(rng, (0, 6), (0, 15)))


def _soft_cover(rng: np.random.Generator) -> dict[str, Any]:
    scene = layout(rng, _profile(rng, (0, 3), (0, 4)))
    target = scene["objects"][0]
    scene["piles"] = [pile for pile in scene["piles"] if pile.get("around") != "target"]
    # A target at the reach's edge would put the cover's centre off the table (stress soft_cover seed 423: an ERROR).
    centre = np.clip(
        np.array(target["position"]) + rng.normal(0.0, 0.03, 2),
        [WORKSPACE.x_range[0], WORKSPACE.y_range[0]],
        [WORKSPACE.x_range[1], WORKSPACE.y_range[1]],
    )
    size = [round(float(rng.uniform(0.26, 0.34)), 3), round(float(rng.uniform(0.22, 0.36)), 3)]
    yaw_deg = round(float(rng.uniform(-90, 90)), 1)
    if _distance_to_rectangle(np.array(WORKSPACE.robot_base[:2]), centre, size, math.radians(yaw_deg)) < (
        WORKSPACE.pedestal_radius + _COVER_BASE_CLEARANCE
    ):
        raise NoScene("the cover would lie over the robot's pedestal")
    scene["covers"] = [{"name": "cover", "size": size, "position": _xy(centre), "yaw_deg": yaw_deg}]
    reach = 0.5 * min(size)
    for obj in scene["objects"][1:]:  # what lies under the cover's edge would prop it up: move it away
        if np.linalg.norm(np.array(obj["position"]) - centre) < reach + 0.08:
            obj["position"] = _xy(_free_xy(rng, {**scene, "objects": [], "covers": []}, reach + 0.1))
    if rng.random() < 0.5:
        shape = str(rng.choice(SHAPES))
        offset = rng.normal(0.0, 1.0, 2)
        offset = 0.07 * offset / max(np.linalg.norm(offset), 1e-6)
        beside = np.array(target["position"]) + offset
        (x0, x1), (y0, y1) = WORKSPACE.x_range, WORKSPACE.y_range
        if not (x0 < beside[0] < x1 and y0 < beside[1] < y1):
            offset = -offset  # a target at the table's edge: the other side (seed 140 put it off the table)
        scene["objects"].append(
            {
                "name": "hidden_distractor",
                "shape": shape,
                "size": random_block(rng, shape),
                "position": _xy(np.array(target["position"]) + offset),
                "color": str(rng.choice(DISTRACTOR_COLORS)),
            }
        )
    return scene


def _multi_pile(rng: np.random.Generator) -> dict[str, Any]:
    scene = layout(rng, _profile(rng, (1, 4), (0, 0)))
    scene["objects"] = []
    scene["piles"] = []
    boxes = int(rng.integers(2, 4))
    for k in range(boxes):
        xy = _free_xy(rng, scene, 0.17)
        name = f"box_{k}"
        scene["bins"].append({"name": name, "size": [0.22, 0.22, 0.10], "position": _xy(xy), "color": "cardboard"})
        if k == 0:
            shape = str(rng.choice(SHAPES))
            scene["objects"].append(
                {
                    "name": "target",
                    "shape": shape,
                    "size": random_block(rng, shape),
                    "position": _xy(xy + rng.uniform(-0.04, 0.04, 2)),
                    "color": "green",
                    "tag": {"epc": TARGET_EPC, "attributes": {"category": "target", "size": "small"}},
                }
            )
            pile = {"name": "heap_0", "around": "target", "count": int(rng.integers(3, 6)), "radius": 0.055}
        else:
            pile = {"name": f"heap_{k}", "center": _xy(xy), "count": int(rng.integers(3, 6)), "radius": 0.05}
        scene["piles"].append({**pile, "size_range": [0.035, 0.06]})
    return scene


def _prioritized_sorting(rng: np.random.Generator) -> dict[str, Any]:
    scene = layout(rng, _profile(rng, (0, 3), (0, 0)))
    scene["objects"], scene["piles"], scene["targets"] = [], [], []
    spot = np.array([-0.22, -0.40 * rng.choice([-1.0, 1.0])])
    scene["bins"] = [{"name": "bin", "size": _BIN_SIZE, "position": _xy(spot), "color": "blue"}]
    if any(np.linalg.norm(np.array(o["position"]) - spot) < 0.3 for o in scene["occluders"]):
        raise NoScene("an occluder stands on the bin's spot")
    fragile, other, untagged = int(rng.integers(2, 5)), int(rng.integers(1, 4)), int(rng.integers(0, 4))
    for k in range(fragile + other + untagged):
        shape = str(rng.choice(SHAPES))
        size = random_block(rng, shape)
        radius = 0.5 * math.hypot(*block_extents(shape, size)[:2])
        obj: dict[str, Any] = {"name": f"item_{k}", "shape": shape, "size": size}
        if k == 0 and scene["occluders"]:  # one item beside a tall box, out of the first view
            o = scene["occluders"][0]
            c, s = math.cos(math.radians(o["yaw_deg"])), math.sin(math.radians(o["yaw_deg"]))
            xy = np.array(o["position"]) + (o["size"][0] / 2 + radius + 0.02) * np.array([c, s])
            if not (REACH_X[0] <= xy[0] <= REACH_X[1] and REACH_Y[0] <= xy[1] <= REACH_Y[1]):
                xy = _free_xy(rng, scene, radius)
        else:
            xy = _free_xy(rng, scene, radius)
        obj["position"] = _xy(xy)
        obj["yaw_deg"] = round(float(rng.uniform(-180, 180)), 1)
        obj["color"] = "green" if k == 0 else str(rng.choice(DISTRACTOR_COLORS))
        if k < fragile:
            epc = f"E200-0000-01{k + 1:02d}"
            obj["tag"] = {"epc": epc, "attributes": {"category": "fragile", "priority": 1}}
            scene["targets"].append(epc)
        elif k < fragile + other:
            obj["tag"] = {"epc": f"E200-0000-02{k + 1:02d}", "attributes": {"category": "clothing", "priority": 2}}
        scene["objects"].append(obj)
    return scene


_KINDS: dict[str, Callable[[np.random.Generator], dict[str, Any]]] = {
    "single_target": _single_target,
    "soft_cover": _soft_cover,
    "multi_pile": _multi_pile,
    "prioritized_sorting": _prioritized_sorting,
}


def stress_scene(kind: str, seed: int, build: Callable[[dict, int], Any], layouts: int = 40) -> dict[str, Any]:
    """One ``stress`` scene of ``kind`` (see the module docstring); ``build(scene, seed)`` makes its world."""
    if kind not in _KINDS:
        raise ValueError(f"unknown stress kind {kind!r} (known: {', '.join(STRESS_KINDS)})")
    rng = np.random.default_rng(np.random.SeedSequence([seed, STRESS_KINDS.index(kind), 7]))
    for _ in range(layouts):
        try:
            scene = _KINDS[kind](rng)
        except NoScene:
            continue
        scene["rf"] = _rf(rng)
        world = build(scene, seed)
        try:
            occluders = {b.body_id for b in world.bodies.values() if b.kind == "occluder"}
            objects = {b.body_id for b in world.bodies.values() if b.kind in ("object", "cover", "bin")}
            found = start_pose(world, rng, occluders, objects, accept=lambda green: True)
        finally:
            world.close()
        if found is None:
            continue
        q, _ = found
        scene["robot"]["start_joints"] = [round(float(v), 6) for v in q]
        world = build(scene, seed)  # the trial's own world: the scene settles with the arm at its start
        try:
            target_names = [world.tag_objects[epc] for epc in scene["targets"]]
            thrown = any(world.ground_truth.object_pose(n)[2, 3] > 0.15 for n in target_names)
            clear = robot_clear(world)
            green = count_green_pixels(world.camera.capture())
        finally:
            world.close()
        if thrown or not clear:
            continue
        scene["generated"] = {"stress_kind": kind, "start_green_pixels": int(green), "rf": dict(scene["rf"])}
        return {"name": f"stress_{kind}_s{seed}", "description": f"Generated stress scene ({kind}).", **scene}
    raise NoScene(f"no {kind} stress scene in {layouts} layouts (seed {seed})")

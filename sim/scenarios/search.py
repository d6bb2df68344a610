"""Scenes for the search the paper measures (Sec. VI): the target out of sight from a random start.

:func:`hidden_target_scene` lays out M occluders spread over the table (each hides its own region),
a green tagged target beside one of them (or anywhere, for M = 0), and N distractors, some heaped in
piles (one possibly on the target). It then builds the world and checks by *rendering*, not by ray
tests alone:

- the target can be seen: some reachable wrist-camera viewpoint sees more than
  :data:`SEEN_GREEN_PIXELS` green pixels (the baseline's stop needs more than 100);
- the start pose, drawn over the reachable hemisphere above the table, sees at least one occluder
  (so an occluded region) but fewer than :data:`HIDDEN_GREEN_PIXELS` green pixels of the target;
- the final world, built from the returned dict, renders its start frame under that bound.

The dict's ``generated`` section records the start frame's green-pixel count, the best viewpoint's
count, the start camera and the straight-line lower bound of the tool's travel (start tool tip to the
top of the target). The same arguments give the same dict; the world it describes must be built with
the same ``seed`` (piles are dropped by the world's own seed).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.ik import solve_ik
from rfgrasp_bt.kinematics import UR5E
from rfgrasp_bt.perception import count_green_pixels
from rfgrasp_bt.planning.seed import look_at_viewpoint

from ..scenario import DEFAULT_START_JOINTS, DISTRACTOR_COLORS, SHAPES

__all__ = [
    "HIDDEN_GREEN_PIXELS",
    "SEEN_GREEN_PIXELS",
    "SceneProfile",
    "hidden_target_scene",
    "NoScene",
    "robot_clear",
]

#: The start frame must show fewer green pixels than this (the baseline grasps above 100).
HIDDEN_GREEN_PIXELS = 100
#: Some reachable viewpoint must show more than this many green pixels (margin over the baseline's 100).
SEEN_GREEN_PIXELS = 150
#: Pixels of occluders the start frame must show: it looks at one or more occluded regions.
START_OCCLUDER_PIXELS = 400
REACH_X = (-0.30, 0.36)
REACH_Y = (-0.50, 0.50)
BASE_KEEP_OUT = 0.17  # m around the pedestal
#: Free gap (m) between two occluders' footprints, so that each hides its own region.
OCCLUDER_GAP = 0.10
#: Clearance (m) of every robot link from everything at the start pose.
START_CLEARANCE = 0.03
TARGET_EPC = "E200-0000-0001"


class NoScene(Exception):
    """No layout or start pose met the checks within the tries; the caller draws a new layout."""


@dataclass(frozen=True)
class SceneProfile:
    """The distribution one scene is drawn from (the paper's grid fixes M and N; stress widens it)."""

    occlusions: int
    distractors: int
    #: Share of occluders that are thin dividers instead of boxes.
    divider_share: float = 0.4
    #: Probability that a pile is heaped on the target (needs 3 or more distractors).
    pile_on_target: float = 0.3
    #: Share of the distractors dropped in piles (the rest lie loose).
    piled_share: float = 0.5
    #: Occluder size multiplier range (1: the paper-like 16-22 cm wide, 18-24 cm tall).
    occluder_scale: tuple[float, float] = (0.8, 1.0)
    #: Probability that the target stands beside an occluder (when there is one); else anywhere reachable.
    target_beside_occluder: float = 1.0


def free_spot(xy: np.ndarray, radius: float, taken: list[tuple[np.ndarray, float]], gap: float = 0.01) -> bool:
    """Whether a footprint of ``radius`` at ``xy`` keeps ``gap`` from every taken one and clear of the pedestal."""
    if np.linalg.norm(xy - np.array(WORKSPACE.robot_base[:2])) < BASE_KEEP_OUT + radius:
        return False
    return all(np.linalg.norm(xy - other) >= radius + r + gap for other, r in taken)


def _in_reach(xy: np.ndarray) -> bool:
    return bool(REACH_X[0] <= xy[0] <= REACH_X[1] and REACH_Y[0] <= xy[1] <= REACH_Y[1])


def random_block(rng: np.random.Generator, shape: str) -> list[float]:
    """A graspable block's size for ``shape`` (box, cylinder, prism), in the scenario schema."""
    if shape == "box":
        return [round(float(v), 3) for v in rng.uniform(0.035, 0.06, 3)]
    if shape == "cylinder":
        return [round(float(rng.uniform(0.035, 0.06)), 3), round(float(rng.uniform(0.04, 0.07)), 3)]
    return [round(float(v), 3) for v in (rng.uniform(0.045, 0.065), rng.uniform(0.04, 0.06), rng.uniform(0.03, 0.045))]


def block_extents(shape: str, size: list[float]) -> np.ndarray:
    return np.array([size[0], size[0], size[1]] if shape == "cylinder" else size, dtype=float)


def _occluders(rng: np.random.Generator, profile: SceneProfile, taken: list[tuple[np.ndarray, float]]) -> list[dict]:
    occluders: list[dict[str, Any]] = []
    for i in range(profile.occlusions):
        for _ in range(400):
            kind = "divider" if rng.random() < profile.divider_share else "box"
            scale = float(rng.uniform(*profile.occluder_scale))
            depth = float(rng.uniform(0.08, 0.12)) * scale if kind == "box" else 0.02
            width = float(rng.uniform(0.16, 0.22)) * scale
            height = float(rng.uniform(0.18, 0.24))
            radius = 0.5 * math.hypot(depth, width)
            xy = np.array(
                [rng.uniform(REACH_X[0] + 0.04, REACH_X[1]), rng.uniform(REACH_Y[0] + 0.04, REACH_Y[1] - 0.04)]
            )
            if free_spot(xy, radius, taken, gap=OCCLUDER_GAP):
                occluders.append(
                    {
                        "name": f"occluder_{i}",
                        "kind": kind,
                        "size": [round(depth, 3), round(width, 3), round(height, 3)],
                        "position": [round(float(xy[0]), 3), round(float(xy[1]), 3)],
                        "yaw_deg": round(float(rng.uniform(-90.0, 90.0)), 1),
                    }
                )
                taken.append((xy, radius))
                break
        else:
            raise NoScene(f"no room for occluder {i}")
    return occluders


def _target(
    rng: np.random.Generator, profile: SceneProfile, occluders: list[dict], taken: list[tuple[np.ndarray, float]]
) -> dict[str, Any]:
    shape = str(rng.choice(SHAPES))
    size = random_block(rng, shape)
    extents = block_extents(shape, size)
    radius = 0.5 * math.hypot(*extents[:2])
    beside = bool(occluders) and rng.random() < profile.target_beside_occluder
    for _ in range(400):
        yaw = float(rng.uniform(-180.0, 180.0))
        if beside:
            o = occluders[int(rng.integers(len(occluders)))]
            c, s = math.cos(math.radians(o["yaw_deg"])), math.sin(math.radians(o["yaw_deg"]))
            normal, along = np.array([c, s]), np.array([-s, c])
            side = rng.choice([-1.0, 1.0])
            behind = o["size"][0] / 2 + max(extents[:2]) / 2 + rng.uniform(0.01, 0.03)
            lateral = rng.uniform(-0.7, 0.7) * o["size"][1] / 2
            xy = np.array(o["position"]) + side * behind * normal + lateral * along
            yaw = o["yaw_deg"]
            # Every body but this occluder (its stored position is the unrounded one).
            others = [t for t in taken if np.linalg.norm(t[0] - np.array(o["position"])) > 0.002]
        else:
            xy = np.array([rng.uniform(*REACH_X), rng.uniform(*REACH_Y)])
            others = taken
        if _in_reach(xy) and free_spot(xy, radius, others, gap=0.01):
            taken.append((xy, radius))
            return {
                "name": "target",
                "shape": shape,
                "size": size,
                "position": [round(float(xy[0]), 3), round(float(xy[1]), 3)],
                "yaw_deg": round(float(yaw), 1),
                "color": "green",
                "tag": {"epc": TARGET_EPC, "attributes": {"category": "target", "size": "small"}},
            }
    raise NoScene("no room for the target")


def _distractors(
    rng: np.random.Generator, profile: SceneProfile, taken: list[tuple[np.ndarray, float]]
) -> tuple[list[dict], list[dict]]:
    """Loose distractors and piles (``around`` the target or at their own centre)."""
    n = profile.distractors
    piles: list[dict[str, Any]] = []
    if n >= 3 and rng.random() < profile.pile_on_target:
        count = int(min(n, rng.integers(2, 4)))
        piles.append({"name": "pile_target", "around": "target", "count": count, "radius": 0.05})
        n -= count
    piled = round(n * profile.piled_share)
    k = 0
    while piled >= 2:
        count = int(min(piled, rng.integers(2, 5)))
        for _ in range(200):
            xy = np.array([rng.uniform(*REACH_X), rng.uniform(*REACH_Y)])
            if free_spot(xy, 0.07, taken, gap=0.02):
                taken.append((xy, 0.07))
                piles.append(
                    {"name": f"pile_{k}", "center": [round(float(xy[0]), 3), round(float(xy[1]), 3)], "count": count}
                )
                piles[-1]["radius"] = 0.05
                break
        else:
            break
        piled, n, k = piled - count, n - count, k + 1
    return loose_distractors(rng, n, taken), piles


def loose_distractors(
    rng: np.random.Generator, count: int, taken: list[tuple[np.ndarray, float]], tries: int = 400
) -> list[dict[str, Any]]:
    """``count`` distractor blocks at free table spots (appended to ``taken``); :class:`NoScene` when crowded."""
    objects: list[dict[str, Any]] = []
    for k in range(count):
        for _ in range(tries):
            xy = np.array([rng.uniform(*REACH_X), rng.uniform(*REACH_Y)])
            shape = str(rng.choice(SHAPES))
            size = random_block(rng, shape)
            radius = 0.5 * math.hypot(*block_extents(shape, size)[:2])
            if free_spot(xy, radius, taken):
                objects.append(
                    {
                        "name": f"distractor_{k}",
                        "shape": shape,
                        "size": size,
                        "position": [round(float(xy[0]), 3), round(float(xy[1]), 3)],
                        "yaw_deg": round(float(rng.uniform(-180, 180)), 1),
                        "color": str(rng.choice(DISTRACTOR_COLORS)),
                    }
                )
                taken.append((xy, radius))
                break
        else:
            raise NoScene(f"no room for distractor {k}")
    return objects


def layout(rng: np.random.Generator, profile: SceneProfile) -> dict[str, Any]:
    """Occluders, target and distractors (no start pose yet); raises :class:`NoScene` when crowded."""
    taken: list[tuple[np.ndarray, float]] = []
    occluders = _occluders(rng, profile, taken)
    target = _target(rng, profile, occluders, taken)
    objects, piles = _distractors(rng, profile, taken)
    return {
        "robot": {"start_joints": list(DEFAULT_START_JOINTS)},
        "targets": [TARGET_EPC],
        "objects": [target, *objects],
        "occluders": occluders,
        "piles": piles,
        "bins": [],
    }


def _camera_ik(world: Any, pose: np.ndarray) -> np.ndarray | None:
    robot = world.robot
    return solve_ik(
        pose,
        np.array(DEFAULT_START_JOINTS),
        robot.base_pose,
        UR5E.flange_to_camera,
        UR5E,
        min_elbow_height=robot.MIN_ELBOW_HEIGHT,
    )


def _looking(position: np.ndarray, look_at: np.ndarray, up_hint: np.ndarray) -> np.ndarray:
    z = look_at - position
    z /= np.linalg.norm(z)
    x = up_hint - np.dot(up_hint, z) * z
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = position
    return pose


def best_view_green_pixels(world: Any, target_center: np.ndarray, enough: int = SEEN_GREEN_PIXELS) -> int:
    """Most green pixels over reachable viewpoints around the target (the arm drawn transparent)."""
    start_camera = world.robot.camera_pose()
    best = 0
    for standoff in (0.30, 0.42):
        for lean in (0.0, 0.5, 1.0):
            for turn in np.linspace(-np.pi, np.pi, 8, endpoint=False) if lean > 0 else (0.0,):
                pose = look_at_viewpoint(target_center, start_camera, standoff, lean, world.robot.base_pose, turn)
                if pose[2, 3] < 0.12 or _camera_ik(world, pose) is None:
                    continue
                best = max(best, count_green_pixels(world.render_view(pose, include_robot=False)))
                if best > enough:
                    return best
    return best


def robot_clear(world: Any) -> bool:
    """Whether every robot link above the shoulder keeps ``START_CLEARANCE`` from every body, the pedestal too.

    The shoulder stands 6 cm off the pedestal and the upper arm at least 5.5 cm in any pose, so the pedestal needs
    no exception (stress sorting seed 411 started with a finger on it). Check it in the world a trial builds, with
    the arm at its start pose while the scene settles: a cover that settled clear of the arm elsewhere drops onto a
    palm held low over it (stress soft_cover seed 375: the palm under the cover from the first tick on).
    """
    robot_id = world.robot.body_id
    for body in world.bodies.values():
        for c in p.getClosestPoints(robot_id, body.body_id, START_CLEARANCE, physicsClientId=world.client):
            if c[3] >= 1:  # any link above the base
                return False
    return True


def start_pose(
    world: Any,
    rng: np.random.Generator,
    occluder_bodies: set[int],
    object_bodies: set[int],
    accept: Callable[[int], bool] = lambda green: green < HIDDEN_GREEN_PIXELS,
    tries: int = 80,
) -> tuple[np.ndarray, int] | None:
    """Joints of a reachable start view that sees an occluded region and passes ``accept(green pixels)``."""
    occluder_centres = [
        np.array(p.getBasePositionAndOrientation(b, physicsClientId=world.client)[0]) for b in sorted(occluder_bodies)
    ]
    base_xy = np.array(WORKSPACE.robot_base[:2])
    for _ in range(tries):
        if occluder_centres and rng.random() < 0.7:
            look = occluder_centres[int(rng.integers(len(occluder_centres)))].copy()
            look[:2] += rng.normal(0.0, 0.05, 2)
            look[2] = 0.05
        else:
            look = np.array([rng.uniform(*REACH_X), rng.uniform(*REACH_Y), 0.02])
        elevation = math.radians(rng.uniform(35.0, 80.0))
        azimuth = rng.uniform(-math.pi, math.pi)
        distance = rng.uniform(0.30, 0.55)
        direction = np.array(
            [math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth), math.sin(elevation)]
        )
        position = look + distance * direction
        over_table = position[0] >= WORKSPACE.x_range[0] and abs(position[1]) <= WORKSPACE.y_range[1]
        if not over_table or not 0.25 <= position[2] <= 0.70 or np.linalg.norm(position[:2] - base_xy) > 0.70:
            continue
        away = np.array([*(look[:2] - base_xy), 0.0])
        roll = rng.uniform(-math.pi / 3, math.pi / 3)
        c, s = math.cos(roll), math.sin(roll)
        up_hint = np.array([c * away[0] - s * away[1], s * away[0] + c * away[1], 0.0])
        if np.linalg.norm(up_hint) < 1e-6:
            continue
        q = _camera_ik(world, _looking(position, look, up_hint / np.linalg.norm(up_hint)))
        if q is None:
            continue
        world.robot.reset_joints(q)
        if not robot_clear(world):
            continue
        green = count_green_pixels(world.camera.capture())
        seen = world.camera.last_segmentation
        # An occluder in view means an occluded region in view; with none, the distractors' shadows.
        wanted, needed = (occluder_bodies, START_OCCLUDER_PIXELS) if occluder_bodies else (object_bodies, 100)
        if int(np.isin(seen, list(wanted)).sum()) >= needed and accept(green):
            return q, green
    return None


def hidden_target_scene(
    rng: np.random.Generator, profile: SceneProfile, seed: int, build: Callable[[dict, int], Any], layouts: int = 40
) -> dict[str, Any]:
    """A scene of ``profile`` whose target the start view does not show; see the module docstring.

    ``build(scene, seed)`` makes the world (``load_world``); it is passed in so this module stays a
    pure function of its arguments and the simulator.
    """
    for _ in range(layouts):
        try:
            scene = layout(rng, profile)
        except NoScene:
            continue
        world = build(scene, seed)
        try:
            target = world.bodies["target"].body_id
            target_center = np.array(p.getBasePositionAndOrientation(target, physicsClientId=world.client)[0])
            best = best_view_green_pixels(world, target_center)
            if best <= SEEN_GREEN_PIXELS:
                continue
            occluders = {b.body_id for b in world.bodies.values() if b.kind == "occluder"}
            objects = {b.body_id for name, b in world.bodies.items() if b.kind == "object" and name != "target"}
            found = start_pose(world, rng, occluders, objects)
        finally:
            world.close()
        if found is None:
            continue
        q, _ = found
        scene["robot"]["start_joints"] = [round(float(v), 6) for v in q]
        world = build(scene, seed)
        try:
            green = count_green_pixels(world.camera.capture())
            tip = world.robot.tool_pose()[:3, 3]
            top = world.ground_truth.object_pose("target")[:3, 3]
            top = top + np.array([0.0, 0.0, _height(scene["objects"][0]) / 2])
            camera = world.robot.camera_pose()[:3, 3]
            clear = robot_clear(world)
        finally:
            world.close()
        if green >= HIDDEN_GREEN_PIXELS or not clear:
            continue
        scene["generated"] = {
            "start_green_pixels": int(green),
            "best_view_green_pixels": int(best),
            "start_camera": [round(float(v), 3) for v in camera],
            "start_tool": [round(float(v), 3) for v in tip],
            "travel_lower_bound": round(float(np.linalg.norm(top - tip)), 3),
        }
        return scene
    raise NoScene(f"no scene with a hidden, reachable target in {layouts} layouts")


def _height(obj: dict[str, Any]) -> float:
    return float(block_extents(obj["shape"], obj["size"])[2])

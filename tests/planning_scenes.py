"""Seeded planner-only scenes: a tag's occluded region hidden behind a box from the start view.

Shared by the planning tests and ``benchmarks/bench_planning.py``; no simulator involved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rfgrasp_bt.interfaces import TagEstimate
from rfgrasp_bt.planning import ObstacleBox

#: A start pose with the wrist camera 0.6 m above the table looking down.
HOME = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])


@dataclass(frozen=True)
class Region:
    mean: np.ndarray
    covariance: np.ndarray
    is_target: bool = False


@dataclass(frozen=True)
class PlannerScene:
    q0: np.ndarray
    regions: list[Region]
    tag: TagEstimate
    boxes: list[ObstacleBox]


def planner_scene(seed: int, regions: int = 3) -> PlannerScene:
    """A tag on the table behind a tall box (seen from the start camera), plus other occluded regions.

    Each other region sits behind a box of its own, so the scene has ``regions`` occlusions.
    """
    rng = np.random.default_rng(seed)
    camera_xy = np.array([0.317, 0.133])  # the HOME camera position over the table
    out_regions, boxes = [], []
    used: list[np.ndarray] = []
    for m in range(regions):
        for _ in range(100):
            xy = np.array([rng.uniform(-0.25, 0.35), rng.uniform(-0.45, 0.45)])
            if np.linalg.norm(xy - camera_xy) > 0.2 and all(np.linalg.norm(xy - u) > 0.22 for u in used):
                break
        used.append(xy)
        toward = (camera_xy - xy) / np.linalg.norm(camera_xy - xy)
        height = rng.uniform(0.12, 0.18)
        box_xy = xy + 0.07 * toward
        half = np.array([0.03, 0.03, height / 2])
        half[:2] += 0.05 * np.abs(toward[::-1])  # wide across the sight line
        boxes.append(ObstacleBox(np.array([*box_xy, height / 2]), half))
        spread = rng.uniform(0.025, 0.04, size=3)
        mean = np.array([*(xy - 0.02 * toward), 0.03])
        out_regions.append(Region(mean, np.diag(spread**2), is_target=(m == 0)))
    tag_xy = out_regions[0].mean[:2] + rng.normal(0.0, 0.01, 2)
    tag = TagEstimate("tag", np.array([*tag_xy, 0.02]), np.diag([1e-4, 1e-4, 4e-4]))
    return PlannerScene(HOME.copy(), out_regions, tag, boxes)


#: Where the sim's default start pose puts the wrist camera over the table (x, y).
START_CAMERA_XY = np.array([0.05, 0.0])


def servo_scenario(seed: int, occlusions: int = 1) -> dict:
    """A pybullet scenario dict: a green tagged target hidden (from the start view) behind a tall wall.

    ``occlusions`` walls stand around the start camera's view on a ring; the target sits in the
    shadow of the first one, the others hide empty table. Seeded, so a test can use a range of scenes.
    """
    rng = np.random.default_rng(seed)
    # The target's wall stands ahead of the camera (where the start view looks); the others fan out
    # to both sides of it.
    first = rng.uniform(-35.0, 35.0)
    others = [first + (1 if k % 2 == 0 else -1) * (75.0 + 30.0 * (k // 2)) for k in range(occlusions - 1)]
    angles = np.clip(np.array([first, *others]), -125.0, 125.0)
    occluders, objects = [], []
    for k, angle in enumerate(np.radians(angles + rng.uniform(-5.0, 5.0, len(angles)))):
        direction = np.array([np.cos(angle), np.sin(angle)])
        radius = rng.uniform(0.17, 0.21)
        wall_xy = START_CAMERA_XY + radius * direction
        height = rng.uniform(0.22, 0.26)
        occluders.append(
            {
                "name": f"wall_{k}",
                "kind": "box",
                "size": [0.06, 0.2, round(float(height), 3)],
                "position": [round(float(v), 3) for v in wall_xy],
                "yaw_deg": round(float(np.degrees(angle)), 1),
                "color": "cardboard",
            }
        )
        if k == 0:
            target_xy = START_CAMERA_XY + (radius + 0.085) * direction
            objects.append(
                {
                    "name": "target",
                    "shape": "box",
                    "size": [0.05, 0.05, 0.05],
                    "position": [round(float(v), 3) for v in target_xy],
                    "color": "green",
                    "tag": {"epc": "E200-0000-0001"},
                }
            )
    return {
        "name": f"servo_{occlusions}_{seed}",
        "description": "target hidden behind a wall from the start view",
        "targets": ["E200-0000-0001"],
        "objects": objects,
        "occluders": occluders,
    }

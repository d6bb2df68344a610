"""Randomised training and evaluation scenes for grasping: a green, tagged target among and under distractors.

Each scene is a scenario dict for :func:`rfgrasp_bt.sim.load_world`: one target block (random shape,
size and yaw, tagged :data:`TARGET_EPC`, green so the colour baseline can train on the same scenes)
somewhere the arm reaches comfortably, a pile of 2-5 untagged distractors dropped around it and, in
six scenes out of ten, one or two more dropped onto it (the simulator's ``piles: around:``).
Seeds below :data:`HELD_OUT_SEED` are for training; evaluation uses seeds from it upwards, so
held-out scenes are never trained on.

Two families (:data:`SCENE_FAMILIES`): ``piles`` (the above, in a patch in front of the robot) and
``search``: the layouts the search suites run on (:func:`rfgrasp_bt.sim.scenarios.search.layout`: 0-5
boxes and thin dividers over the whole reachable table, the target beside one of them, 1-15
distractors loose and in piles, sometimes on the target), without their start-pose checks.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["TARGET_EPC", "HELD_OUT_SEED", "SCENE_FAMILIES", "grasp_scene", "search_grasp_scene", "scene_for"]

TARGET_EPC = "E200-GRASP-TARGET"
HELD_OUT_SEED = 1_000_000


def grasp_scene(seed: int) -> dict[str, Any]:
    """The scenario dict of scene ``seed`` (same seed, same scene)."""
    rng = np.random.default_rng(seed)
    shape = str(rng.choice(["box", "box", "cylinder", "prism"]))
    if shape == "cylinder":
        size = [round(float(rng.uniform(0.035, 0.05)), 3), round(float(rng.uniform(0.04, 0.06)), 3)]
    else:
        size = [
            round(float(v), 3) for v in (rng.uniform(0.04, 0.06), rng.uniform(0.03, 0.045), rng.uniform(0.03, 0.05))
        ]
    x, y = float(rng.uniform(0.05, 0.28)), float(rng.uniform(-0.22, 0.22))
    piles: list[dict[str, Any]] = [
        {
            "name": "clutter",
            "around": "target",
            "count": int(rng.integers(2, 6)),
            "radius": round(float(rng.uniform(0.045, 0.07)), 3),
            "size_range": [0.03, 0.055],
        }
    ]
    if rng.random() < 0.6:  # items dropped onto the target itself
        piles.append({"name": "on_top", "around": "target", "count": int(rng.integers(1, 3)), "radius": 0.012})
    return {
        "name": f"grasp_training_{seed}",
        "description": "grasp training scene: a tagged green target in a pile of distractors",
        "targets": [TARGET_EPC],
        "objects": [
            {
                "name": "target",
                "shape": shape,
                "size": size,
                "position": [round(x, 3), round(y, 3)],
                "yaw_deg": round(float(rng.uniform(-90, 90)), 1),
                "color": "green",
                "tag": {"epc": TARGET_EPC, "attributes": {"category": "target"}},
            }
        ],
        "piles": piles,
    }


def search_grasp_scene(seed: int) -> dict[str, Any]:
    """Scene ``seed`` of the ``search`` family: a search-suite layout with M in 0-5 and N in 1-15."""
    from ..sim.scenarios.search import NoScene, SceneProfile, layout  # the simulator's layouts, when training

    rng = np.random.default_rng([seed, 7])
    for _ in range(50):
        profile = SceneProfile(occlusions=int(rng.integers(0, 6)), distractors=int(rng.integers(1, 16)))
        try:
            scene = layout(rng, profile)
        except NoScene:
            continue
        name = f"grasp_search_{seed}"
        return {"name": name, "description": "grasp training scene: a search-suite layout", **scene}
    raise RuntimeError(f"no search layout for grasp scene {seed} in 50 draws")


#: Scene family name -> scene of a seed.
SCENE_FAMILIES: dict[str, Callable[[int], dict[str, Any]]] = {"piles": grasp_scene, "search": search_grasp_scene}


def scene_for(family: str, seed: int) -> dict[str, Any]:
    """Scene ``seed`` of ``family`` (one of :data:`SCENE_FAMILIES`)."""
    if family not in SCENE_FAMILIES:
        raise ValueError(f"unknown scene family {family!r}; choose one of {', '.join(SCENE_FAMILIES)}")
    return SCENE_FAMILIES[family](seed)

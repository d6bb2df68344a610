"""The paper's search scenes (Sec. VI): a random start that sees occluded regions but not the target.

Every invariant is checked on a fresh world built from the returned dict, by rendering, on seeds
that the generator's own retry loop never saw.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from rfgrasp_bt.perception import count_green_pixels
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.sim.scenarios import PAPER_GRID, generate
from rfgrasp_bt.sim.scenarios.search import (
    HIDDEN_GREEN_PIXELS,
    OCCLUDER_GAP,
    SEEN_GREEN_PIXELS,
    best_view_green_pixels,
    robot_clear,
)

#: Every cell of the grid on two seeds each, the seeds chosen away from those used while writing the generator.
CASES = [(m, n, seed) for (m, n), seed in itertools.product(PAPER_GRID, (23, 57))]


def _footprint_gap(a: dict, b: dict) -> float:
    """Distance between two occluders' bounding circles (a lower bound of their footprints' gap)."""
    ra, rb = (0.5 * math.hypot(o["size"][0], o["size"][1]) for o in (a, b))
    return float(np.linalg.norm(np.subtract(a["position"], b["position"]))) - ra - rb


@pytest.mark.slow
@pytest.mark.parametrize(("m", "n", "seed"), CASES)
def test_the_start_frame_hides_the_target_that_some_reachable_view_shows(m: int, n: int, seed: int) -> None:
    scene = generate(occlusions=m, distractors=n, seed=seed)
    assert scene == generate(occlusions=m, distractors=n, seed=seed), "the same arguments give the same scene"
    assert len(scene["occluders"]) == m
    assert len(scene["objects"]) - 1 + sum(p["count"] for p in scene["piles"]) == n
    for a, b in itertools.combinations(scene["occluders"], 2):
        assert _footprint_gap(a, b) >= OCCLUDER_GAP - 1e-3, "each occluder hides its own region"
    with load_world(scene, seed=seed) as world:
        assert robot_clear(world), "the start pose keeps clear of everything"
        frame = world.camera.capture()
        green = count_green_pixels(frame)
        assert green < HIDDEN_GREEN_PIXELS
        assert green == scene["generated"]["start_green_pixels"]
        if m:
            occluder_ids = [b.body_id for b in world.bodies.values() if b.kind == "occluder"]
            assert np.isin(world.camera.last_segmentation, occluder_ids).sum() >= 400, "an occluded region in view"
        target = world.ground_truth.object_pose("target")[:3, 3]
        assert best_view_green_pixels(world, target) > SEEN_GREEN_PIXELS
        tip = world.robot.tool_pose()[:3, 3]
        assert scene["generated"]["travel_lower_bound"] == pytest.approx(np.linalg.norm(target - tip), abs=0.05)


def test_start_poses_differ_between_seeds_and_the_suite_keeps_both_systems_on_one_scene() -> None:
    from rfgrasp_bt.eval.suite import load_suite

    starts = {tuple(generate(occlusions=1, distractors=1, seed=s)["robot"]["start_joints"]) for s in range(5)}
    assert len(starts) == 5
    trials = load_suite("paper").trials(seeds=1)
    by_scenario: dict[str, list] = {}
    for spec in trials:
        by_scenario.setdefault(spec.scenario_name, []).append(spec.scenario)
    assert all(len(v) == 2 and v[0] == v[1] for v in by_scenario.values())
    assert all(v[0]["generate"]["start"] == "hidden" for v in by_scenario.values())


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["single_target", "soft_cover", "multi_pile", "prioritized_sorting"])
def test_stress_scenes_load_settled_with_their_targets_and_rf_faults(kind: str) -> None:
    from rfgrasp_bt.sim.scenarios import generate_stress

    for seed in (31, 77):
        scene = generate_stress(kind, seed)
        assert scene == generate_stress(kind, seed)
        assert scene["generated"]["stress_kind"] == kind
        with load_world(scene, seed=seed) as world:
            assert robot_clear(world), "the start pose keeps clear of everything, in the trial's own world"
            assert world.rfid.model.outlier_rate == scene["rf"]["outlier_rate"]
            for epc in scene["targets"]:
                assert world.ground_truth.tag_position(epc)[2] < 0.15, "targets rest on the table or in a box"
            if kind == "soft_cover":
                assert scene["covers"], "the target lies under a cover"
            if kind == "prioritized_sorting":
                assert "bin" in world.places() and len(scene["targets"]) >= 2


@pytest.mark.slow
def test_no_stress_start_touches_anything_in_the_world_the_trial_builds() -> None:
    """Stress sorting seed 411 started with a finger on the pedestal (the check skipped it), soft_cover 375 with its
    cover dropped on the palm (the pose was checked where the cover had settled with the arm elsewhere)."""
    from rfgrasp_bt.sim.scenarios import generate_stress

    for kind, seed in (("prioritized_sorting", 411), ("soft_cover", 375), ("soft_cover", 365)):
        scene = generate_stress(kind, seed)
        with load_world(scene, seed=seed) as world:
            assert robot_clear(world), f"{kind} {seed}"
            for _ in range(5):
                world.step()
            assert (world.metrics()["collisions"], world.metrics()["cover_touches"]) == (0, 0), f"{kind} {seed}"
    # 411's start before the check took the pedestal in: the right finger on it.
    touching = generate_stress("prioritized_sorting", 411)
    touching["robot"]["start_joints"] = [-2.397738, -1.591808, 2.833699, -2.210634, -2.358628, 0.052979]
    with load_world(touching, seed=411) as world:
        assert not robot_clear(world)
        world.step()
        assert world.ground_truth.collision_log[0][1:] == ("right_finger", "pedestal")


def test_a_cover_over_a_target_at_the_reachs_edge_stays_on_the_table() -> None:
    """Stress soft_cover seed 423: the cover's centre, drawn round a target at x = 0.36, fell at x = 0.43, off the
    table: the scene did not load and the trial was an ERROR."""
    from rfgrasp_bt.config import WORKSPACE
    from rfgrasp_bt.sim.scenarios import generate_stress

    scene = generate_stress("soft_cover", 423)
    (cover,) = scene["covers"]
    assert WORKSPACE.x_range[0] <= cover["position"][0] <= WORKSPACE.x_range[1]
    assert WORKSPACE.y_range[0] <= cover["position"][1] <= WORKSPACE.y_range[1]
    with load_world(scene, seed=423) as world:
        assert "cover" in world.bodies


def test_the_stress_suite_has_200_trials_over_the_four_trees() -> None:
    from rfgrasp_bt.eval.suite import load_suite

    trials = load_suite("stress").trials()
    assert len(trials) == 200
    assert {Path(t.tree).name for t in trials} == {
        "single_target.yaml",
        "soft_cover.yaml",
        "multi_pile.yaml",
        "prioritized_sorting.yaml",
    }


def test_a_distractor_hidden_beside_a_target_at_the_reachs_edge_stays_on_the_table() -> None:
    """Stress soft_cover seed 140: the target at the corner of the reach, the distractor 7 cm beyond it was off
    the table and the trial an ERROR; it goes to the target's other side."""
    from rfgrasp_bt.sim.scenarios import generate_stress

    scene = generate_stress("soft_cover", 140)
    hidden = next(o for o in scene["objects"] if o["name"] == "hidden_distractor")
    target = np.array(scene["objects"][0]["position"])
    assert np.linalg.norm(np.array(hidden["position"]) - target) == pytest.approx(0.07, abs=2e-3)
    with load_world(scene, seed=140) as world:
        assert "hidden_distractor" in world.bodies


@pytest.mark.slow
def test_a_soft_cover_never_lies_over_the_robots_pedestal() -> None:
    """Stress soft_cover seed 277: a cover whose corner reached over the pedestal draped round the shoulder, which
    touched it from the first tick on (15 of the run's 18 contacts)."""
    from rfgrasp_bt.config import WORKSPACE
    from rfgrasp_bt.sim.scenarios import generate_stress

    for seed in (277, 31, 77):
        scene = generate_stress("soft_cover", seed)
        (cover,) = scene["covers"]
        yaw = math.radians(cover["yaw_deg"])
        offset = np.subtract(WORKSPACE.robot_base[:2], cover["position"])
        local = [
            math.cos(yaw) * offset[0] + math.sin(yaw) * offset[1],
            -math.sin(yaw) * offset[0] + math.cos(yaw) * offset[1],
        ]
        gap = np.linalg.norm(np.maximum(np.abs(local) - 0.5 * np.array(cover["size"]), 0.0))
        assert gap >= WORKSPACE.pedestal_radius + 0.05, f"seed {seed}: the cover reaches within {gap:.2f} m of the base"
    with load_world(generate_stress("soft_cover", 277), seed=277) as world:
        for _ in range(40):
            world.step()
        assert world.metrics()["collisions"] == 0, "nothing rests on the arm"

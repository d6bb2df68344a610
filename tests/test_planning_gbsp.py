"""GBSP planner: lowers the predicted cost from the seed, keeps every constraint, falls back on failure."""

from __future__ import annotations

import numpy as np
import pytest
from planning_scenes import HOME, planner_scene

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.kinematics import UR5E, arm_spheres, camera_pose, sphere_centres
from rfgrasp_bt.planning import GBSPPlanner, ObstacleBox, PlannerConfig, PlanResult, gbsp


def assert_constraints_hold(result: PlanResult, boxes: list[ObstacleBox], config: PlannerConfig) -> None:
    """Checked with the numeric FK, independently of the planner's symbolic model."""
    base = WORKSPACE.base_pose()
    q = result.joint_trajectory
    assert np.all(q >= UR5E.lower_limits) and np.all(q <= UR5E.upper_limits)
    assert np.all(np.abs(np.diff(q, axis=0)) <= config.step_limit + 1e-6)
    np.testing.assert_array_equal(result.controls[-1], 0.0)  # u_T = 0
    for qt in q[1:]:
        for sphere, centre in zip(arm_spheres(), sphere_centres(qt, base), strict=True):
            assert centre[2] - sphere.radius >= config.table_margin - 1e-4, sphere.name
            for box in boxes:
                assert box.distance(centre) - sphere.radius >= config.obstacle_margin - 1e-4, sphere.name


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_optimised_trajectory_lowers_predicted_cost_and_sees_the_tag_region(seed: int) -> None:
    scene = planner_scene(seed, regions=3)
    planner = GBSPPlanner()
    result = planner.plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    assert not result.used_fallback, result.message
    assert result.cost < 0.9 * result.seed_cost
    assert result.target_index == 0
    traces = result.predicted_traces
    assert traces[-1, 0] < 0.3 * traces[0, 0]  # the tag's region gets looked at
    assert_constraints_hold(result, scene.boxes, planner.config)
    assert np.linalg.norm(result.joint_trajectory[-1] - scene.q0) > 0.1  # it moved: not the start pose


def test_rf_bias_favours_the_tag_region_and_unbiased_spreads_over_regions() -> None:
    scene = planner_scene(4, regions=3)
    biased = GBSPPlanner().plan(scene.q0, scene.regions, scene.tag, scene.boxes, rf_bias=True)
    unbiased = GBSPPlanner().plan(scene.q0, scene.regions, None, scene.boxes, rf_bias=False)
    reduction_b = biased.predicted_traces[-1] / biased.predicted_traces[0]
    reduction_u = unbiased.predicted_traces[-1] / unbiased.predicted_traces[0]
    assert reduction_b[0] < reduction_u[0]
    assert unbiased.target_index is None
    assert np.mean(reduction_u[1:]) < np.mean(reduction_b[1:])


def test_warm_started_replan_continues_from_the_executed_steps() -> None:
    scene = planner_scene(1, regions=3)
    planner = GBSPPlanner()
    first = planner.plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    q1 = first.joint_trajectory[3]
    second = planner.plan(q1, scene.regions, scene.tag, scene.boxes, elapsed_steps=3, executed_steps=3)
    assert not second.used_fallback, second.message
    assert second.cost <= second.seed_cost
    np.testing.assert_allclose(second.joint_trajectory[0], q1)
    assert_constraints_hold(second, scene.boxes, planner.config)


class _DivergingSolver:
    """Stands in for a solver that diverges: every joint at full step, into the table."""

    def __call__(self, **args: object) -> dict:
        x0 = np.asarray(args["x0"])
        return {"x": np.ones_like(x0), "lam_g": np.zeros(1), "lam_x": np.zeros_like(x0)}

    def stats(self) -> dict:
        return {"return_status": "Search_Direction_Becomes_Too_Small", "iter_count": 7, "success": False}


def test_infeasible_solver_result_takes_the_clipped_seed(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = planner_scene(0, regions=2)
    planner = GBSPPlanner()
    seed = planner.plan(scene.q0, scene.regions, scene.tag, []).seed_trajectory
    blocker = ObstacleBox(camera_pose(seed[-1], WORKSPACE.base_pose())[:3, 3], np.full(3, 0.02))  # on the seed
    boxes = [*scene.boxes, blocker]
    shape = (planner.config.max_regions, gbsp.box_count(len(boxes), planner.config.max_boxes))
    planner._solver(*shape)
    monkeypatch.setitem(planner._solvers, shape, _DivergingSolver())
    result = planner.plan(scene.q0, scene.regions, scene.tag, boxes)
    assert result.used_fallback
    assert "infeasible" in result.message and "fell back to the clipped seed" in result.message
    assert_constraints_hold(result, boxes, planner.config)
    # The clipped seed: the seed's own steps as far as they stay feasible, then holding still.
    trajectory, seed_now = result.joint_trajectory, result.seed_trajectory
    moved = np.max(np.abs(np.diff(trajectory, axis=0)), axis=1)
    followed = int(np.argmax(moved == 0.0)) if np.any(moved == 0.0) else len(moved)
    assert followed >= 1, "the seed moves before anything stops it"
    np.testing.assert_allclose(trajectory[: followed + 1], seed_now[: followed + 1], atol=1e-9)
    assert np.all(moved[followed:] == 0.0)


def test_start_breaking_a_margin_relaxes_that_bound_instead_of_failing() -> None:
    scene = planner_scene(0, regions=2)
    planner = GBSPPlanner()
    camera = planner.plan(scene.q0, scene.regions, scene.tag, []).camera_path[0]
    near = ObstacleBox(camera + np.array([0.0, 0.0, -0.115]), np.array([0.1, 0.1, 0.05]))  # 1 cm below the camera
    result = planner.plan(scene.q0, scene.regions, scene.tag, [*scene.boxes, near])
    assert "relaxed" in result.message and not result.used_fallback
    base = WORKSPACE.base_pose()
    for k, sphere in enumerate(arm_spheres()):
        clearance = [near.distance(sphere_centres(q, base)[k]) - sphere.radius for q in result.joint_trajectory]
        # Each sphere keeps the margin, or, where it started inside it, gets no closer (up to the
        # planner's smoothing of the box distance, at most log(3)/200 + 1 mm).
        assert min(clearance[1:]) >= min(planner.config.obstacle_margin, clearance[0]) - 7e-3, sphere.name


def test_solver_exception_takes_the_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = planner_scene(2, regions=3)
    planner = GBSPPlanner()

    def broken(**_: object) -> None:
        raise RuntimeError("qpOASES: QP infeasible")

    shape = (planner.config.max_regions, gbsp.box_count(len(scene.boxes), planner.config.max_boxes))
    planner._solver(*shape)
    monkeypatch.setitem(planner._solvers, shape, broken)
    result = planner.plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    assert result.used_fallback and "raised" in result.message
    assert result.cost == pytest.approx(result.seed_cost) or result.cost <= result.seed_cost
    assert_constraints_hold(result, scene.boxes, planner.config)


def test_rf_bias_needs_a_tag_estimate() -> None:
    scene = planner_scene(0, regions=1)
    with pytest.raises(ValueError, match="tag estimate"):
        GBSPPlanner().plan(HOME, scene.regions, None, scene.boxes, rf_bias=True)


def test_no_regions_holds_still() -> None:
    result = GBSPPlanner().plan(HOME, [], None, [], rf_bias=False)
    assert not result.used_fallback or "seed" in result.message
    assert np.max(np.abs(result.joint_trajectory - HOME)) < 1e-3


def test_plan_evaluates_each_trajectory_once_and_plans_as_without_memoising(monkeypatch: pytest.MonkeyPatch) -> None:
    config = PlannerConfig(max_regions=1)
    scene = planner_scene(0, regions=1)
    calls: list[int] = []

    class Counted(gbsp._Memoised):
        def __call__(self, *args: np.ndarray):
            calls.append(len(self._results))
            return super().__call__(*args)

    class Unmemoised(gbsp._Memoised):
        def __call__(self, *args: np.ndarray):
            return self.function(*args)

    monkeypatch.setattr(gbsp, "_Memoised", Counted)
    memoised = GBSPPlanner(config).plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    assert len(calls) > len(set(calls)), "some (trajectory, parameters) pairs were asked for again"
    monkeypatch.setattr(gbsp, "_Memoised", Unmemoised)
    direct = GBSPPlanner(config).plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    assert memoised.cost == direct.cost and memoised.seed_cost == direct.seed_cost
    np.testing.assert_array_equal(memoised.joint_trajectory, direct.joint_trajectory)
    np.testing.assert_array_equal(memoised.predicted_traces, direct.predicted_traces)


def test_a_box_beside_the_arm_is_planned_around_when_many_boxes_crowd_the_regions() -> None:
    """More boxes than the planner takes: the one beside the arm's path stays in (paper M3N10 seed 18, where
    fragments of a pile crowded the regions and the plan drove the open jaws into the wall they stood by)."""
    scene = planner_scene(0, regions=3)
    config = PlannerConfig()
    free = GBSPPlanner(config).plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    base = WORKSPACE.base_pose()
    spheres = arm_spheres()
    tip = [s.name for s in spheres].index("fingertips")

    def centres(q: np.ndarray) -> np.ndarray:
        return sphere_centres(q, base, spheres=spheres)

    def clearance_at_start(box: ObstacleBox) -> float:
        return min(box.distance(c) - s.radius for c, s in zip(centres(scene.q0), spheres, strict=True))

    # A thin wall where the free plan's fingertips go next, clear of the arm where it stands but near it.
    walls = [ObstacleBox(centres(q)[tip], np.array([0.02, 0.02, 0.02])) for q in free.joint_trajectory[2:]]
    wall = next(w for w in walls if config.obstacle_margin + 0.01 < clearance_at_start(w) < config.near_box_distance)
    crowd = [
        ObstacleBox(region.mean + offset, np.full(3, 0.005))
        for region in scene.regions
        for offset in (np.array([0.03, 0.0, 0.0]), np.array([0.0, 0.03, 0.0]), np.array([-0.03, 0.0, 0.0]))
    ]
    boxes = [*crowd, *scene.boxes, wall]
    assert len(boxes) > config.max_boxes
    result = GBSPPlanner(config).plan(scene.q0, scene.regions, scene.tag, boxes)
    assert_constraints_hold(result, [wall], config)


def test_handed_jacobian_is_casadis_own_to_the_bit() -> None:
    """The solver's Jacobian, assembled from one per time step, equals casadi's AD of the whole problem exactly:
    the solver's iterates amplify any rounding difference (3e-17 moved a plan by 0.6 rad)."""
    scene = planner_scene(2, regions=3)
    planner = GBSPPlanner()
    setup = planner._setup(scene.q0, scene.regions, scene.tag, scene.tag, scene.boxes, 0)
    problem = setup.problem
    own = problem.nlp.factory("own", ["x", "p"], ["f", "grad:f:x", "g", "jac:g:x"])
    assert problem.jac_fg.sparsity_out(3) == own.sparsity_out(3)
    rng = np.random.default_rng(0)
    for slope in planner.config.slopes:
        v = rng.uniform(-1.0, 1.0, problem.nlp.size1_in(0))
        p = setup.params.vector(slope)
        expected = [np.asarray(e) for e in own(v, p)]
        for got, want in zip(problem.jac_fg(v, p), expected, strict=True):
            np.testing.assert_array_equal(np.asarray(got), want)
        g, jacobian = problem.jac_g(v, p)
        np.testing.assert_array_equal(np.asarray(g), expected[2])
        np.testing.assert_array_equal(np.asarray(jacobian), expected[3])


def test_plans_are_those_of_casadis_own_jacobian(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = planner_scene(0, regions=3)

    def plans() -> list[PlanResult]:
        planner = GBSPPlanner()
        first = planner.plan(scene.q0, scene.regions, scene.tag, scene.boxes)
        q = first.joint_trajectory[3]
        return [first, planner.plan(q, scene.regions, scene.tag, scene.boxes, elapsed_steps=3, executed_steps=3)]

    handed = plans()
    options = GBSPPlanner._solver_options

    def without_jacobian(self: GBSPPlanner, problem: gbsp._Problem) -> dict:
        return {k: v for k, v in options(self, problem).items() if k != "jac_fg"}

    monkeypatch.setattr(GBSPPlanner, "_solver_options", without_jacobian)
    for ours, casadis in zip(handed, plans(), strict=True):
        np.testing.assert_array_equal(ours.joint_trajectory, casadis.joint_trajectory)
        assert ours.cost == casadis.cost and ours.iterations == casadis.iterations


def test_a_plan_that_lowers_the_elbow_is_solved_again_with_it_kept_up() -> None:
    """The elbow check, with a shoulder-lift range narrowed around HOME's so that the free plan leaves it: the plan
    returned keeps to the range; a plan that keeps to it is the free plan itself, bit for bit."""
    scene = planner_scene(0, regions=3)
    free = GBSPPlanner(PlannerConfig(shoulder_lift_range=None)).plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    lift = free.joint_trajectory[:, 1]
    assert np.ptp(lift) > 0.1, "the free plan moves the shoulder lift"
    narrow = PlannerConfig(shoulder_lift_range=(HOME[1] - 0.1, HOME[1] + 0.1))  # kept to HOME +- 0.05 with the margin
    kept = GBSPPlanner(narrow).plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    assert "solved again with the elbow kept up" in kept.message
    assert np.all(np.abs(kept.joint_trajectory[:, 1] - HOME[1]) <= 0.05 + 1e-4)
    assert not kept.used_fallback and kept.cost < kept.seed_cost
    assert_constraints_hold(kept, scene.boxes, narrow)

    wide = PlannerConfig(shoulder_lift_range=(lift.min() - 0.1, lift.max() + 0.1))
    same = GBSPPlanner(wide).plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    assert "elbow" not in same.message
    np.testing.assert_array_equal(same.joint_trajectory, free.joint_trajectory)


def test_a_start_with_the_elbow_down_may_raise_it_but_not_lower_it() -> None:
    """Started outside the range (the shoulder lift below -pi), the plan gets no further from it than the start."""
    scene = planner_scene(0, regions=3)
    q0 = scene.q0.copy()
    q0[1] = -np.pi - 0.2
    free = GBSPPlanner(PlannerConfig(shoulder_lift_range=None)).plan(q0, scene.regions, scene.tag, scene.boxes)
    assert free.joint_trajectory[:, 1].min() < q0[1] - 0.1, "free, this plan lowers the elbow further"
    result = GBSPPlanner().plan(q0, scene.regions, scene.tag, scene.boxes)
    assert "solved again with the elbow kept up" in result.message
    assert np.all(result.joint_trajectory[:, 1] >= q0[1] - 2e-4)
    assert result.joint_trajectory[:, 1].max() > q0[1] + 0.1  # it does raise it


def test_a_problem_carries_the_scenes_own_boxes_and_a_replan_that_meets_one_more_starts_from_the_previous_plan() -> (
    None
):
    """Problems were padded to 2, 4 or 8 boxes, each padding box as dear as a real one; with a shape per box count,
    the map growing a box between replans must not throw the previous plan away."""
    assert [gbsp.box_count(n, 8) for n in (0, 1, 5, 8, 11)] == [1, 1, 5, 8, 8]
    scene = planner_scene(0, regions=3)
    planner = GBSPPlanner()
    first = planner.plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    boxes = [*scene.boxes, ObstacleBox(np.array([0.35, -0.55, 0.02]), np.full(3, 0.02))]  # far from the arm
    q = first.joint_trajectory[3]
    warm = planner.plan(q, scene.regions, scene.tag, boxes, elapsed_steps=3, executed_steps=3)
    planner.forget_plan()
    cold = planner.plan(q, scene.regions, scene.tag, boxes, elapsed_steps=3)
    assert not warm.used_fallback and not cold.used_fallback
    assert warm.slope == first.slope and warm.iterations < cold.iterations, "one stage, from the previous plan"
    assert warm.cost < warm.seed_cost
    assert_constraints_hold(warm, boxes, planner.config)

"""Summary table and figure: Table I layout with the paper's figures, metrics as the paper defines them."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from rfgrasp_bt.eval import TrialResult, TrialSpec
from rfgrasp_bt.eval.figure import plot_distance
from rfgrasp_bt.eval.summary import render_summary


def make(system: str, m: int, n: int, seed: int, **metrics: object) -> tuple[TrialSpec, TrialResult]:
    spec = TrialSpec(
        suite="t",
        system=system,
        label={"rfgrasp": "RF-Grasp", "baseline": "Baseline"}[system],
        kind="synthetic",
        scenario_name=f"M{m}N{n}",
        scenario={"generate": {"occlusions": m, "distractors": n}},
        seed=seed,
    )
    values: dict = dict(
        completed=True,
        status="SUCCESS",
        travelled_distance=1.0,
        exploration_distance=0.5,
        exploration_succeeded=True,
        grasp_attempts=1,
        grasp_successes=1,
        replans=0,
        ticks=10,
        sim_time=1.0,
        wall_time=0.1,
        planning_time=0.0,
    )
    values.update(metrics)
    return spec, TrialResult(trial_id=spec.trial_id, spec=spec.to_dict(), **values)


def test_table_i_layout_with_paper_figures_and_paper_metrics(tmp_path: Path) -> None:
    pairs = [
        make("baseline", 3, 10, 0, travelled_distance=3.0, grasp_attempts=2, grasp_successes=1),
        make(
            "baseline",
            3,
            10,
            1,
            completed=False,
            status="FAILURE",
            travelled_distance=9.0,
            exploration_distance=5.5,
            exploration_succeeded=False,
            grasp_attempts=4,
            grasp_successes=0,
            failure="exploration travelled 5.50 m, over the 5 m budget",
        ),
        make("rfgrasp", 3, 10, 0, travelled_distance=1.0),
        make(
            "rfgrasp",
            3,
            10,
            1,
            travelled_distance=2.0,
            grasp_attempts=2,
            grasp_successes=1,
            collisions=1,
            cover_touches=3,
        ),
        make("rfgrasp", 0, 5, 0, travelled_distance=0.5),
    ]
    specs = [s for s, _ in pairs]
    results = {r.trial_id: r for _, r in pairs}
    unfinished = replace(specs[-1], seed=1)
    md = render_summary([*specs, unfinished], results, "t")

    assert "Trials finished: 5 of 6." in md
    assert "| System | M=3 N=10 | M=0 N=5 | All |" in md
    assert "| Baseline | 1/2 (8/10) | – | 1/2 |" in md
    assert "| RF-Grasp | 2/2 (10/10) | 1/1 (10/10) | 3/3 |" in md
    # Distance over completed trials only; the paper's mean +- std beside ours; the ratio of means.
    assert "| M=3 | 3.00 ± 0.00 (n=1) | 3.20 ± 1.57 | 1.50 ± 0.71 (n=2) | 1.80 ± 0.37 | 0.50 |" in md
    # The goal counts unfinished trials as not completed.
    assert "- RF-Grasp completes every trial: 3/4 NOT met" in md
    assert "- M=3: RF-Grasp 1.50 m vs the paper's 1.80 m: met; 0.50x the baseline (goal <= 0.6x): met" in md
    # Grasp efficiency over trials whose exploration succeeded (the failed baseline trial is left out).
    assert "| Baseline | 50% (1/2) | 1 | 68% |" in md
    assert "| RF-Grasp | 75% (3/4) | 3 | 78% |" in md
    assert "| Baseline | M3N10 | 1 | FAILURE | 0 | exploration travelled 5.50 m, over the 5 m budget |" in md
    # Collisions, cover touches (a link on a soft cover: counted apart) and errors per system.
    assert "| Baseline | 2 | 0 | 0.00 | 0 | 0 | 0 | 0 |" in md
    assert "| RF-Grasp | 3 | 1 | 0.33 | 1 | 3 | 0 | 0 |" in md

    png = plot_distance(specs, results, tmp_path / "fig" / "distance.png", "t")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(png.parent.glob(".*tmp*"))


def test_named_scenarios_compare_with_the_generalized_tasks(tmp_path: Path) -> None:
    spec, result = make("rfgrasp", 0, 0, 0, travelled_distance=2.5)
    spec = replace(spec, scenario_name="soft_cover", scenario={"file": "sim/scenarios/soft_cover.yaml"})
    result = replace(result, trial_id=spec.trial_id, spec=spec.to_dict())
    md = render_summary([spec], {spec.trial_id: result}, "g")
    assert "| RF-Grasp | 1/1 (5/5) | 1/1 |" in md
    assert "| soft_cover | 2.50 ± 0.00 (n=1) | 2.68 ± 0.98 |" in md
    assert plot_distance([spec], {spec.trial_id: result}, tmp_path / "g.png", "g").exists()


def test_grasps_that_held_nothing_are_counted_by_why() -> None:
    pairs = [
        make("rfgrasp", 3, 10, 0, grasp_attempts=4, grasp_failures={"nothing_held": 1, "descent_blocked": 1}),
        make("rfgrasp", 3, 10, 1, grasp_attempts=2, grasp_failures={"descent_deflected": 1, "refused": 2}),
        make("baseline", 3, 10, 0),
    ]
    md = render_summary([s for s, _ in pairs], {r.trial_id: r for _, r in pairs}, "t")
    header = (
        "| System | attempts | held nothing | unreachable | approach blocked | descent blocked | descent deflected "
        "| lift stalled | jaws forced | nothing held | refused (no attempt) |"
    )
    assert header in md
    assert "| RF-Grasp | 6 | 3 | 0 | 0 | 1 | 1 | 0 | 0 | 1 | 2 |" in md
    assert "| Baseline |" not in md.split("by why")[1].split("##")[0], "no failures recorded: no row"


def test_results_without_failure_counts_show_no_failure_table() -> None:
    spec, result = make("rfgrasp", 3, 10, 0)
    assert "by why" not in render_summary([spec], {spec.trial_id: result}, "t")

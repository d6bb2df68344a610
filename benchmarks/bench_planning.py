"""Servoing planner figures: time per replan (first and warm re-solve) and both explorers' travel.

    .venv/bin/python benchmarks/bench_planning.py [--scenes 5] [--explorer-scenes 3] [--no-explorers]
        [--regions 1,3,5] [--baseline-ref COMMIT]  # + the same solves on COMMIT, interleaved (baseline.py)

Part 1 plans T = 10 steps for M = 1, 3, 5 occluded regions on seeded planner-only scenes
(``tests/planning_scenes.py``): the cold first solve (slope continuation from the seed) and the
receding-horizon warm re-solves (3 steps executed between replans), median and max, wall clock.
Building the problems and one solver per shape (once per process; solvers again per search, about
0.5 s per shape) is reported apart ("build": the shape of the first scene, problem and solver). Part 2 runs
``rf_visual_servo`` with and without RF on pybullet scenes with 3 occlusions and prints the tool-tip travel of each.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import baseline  # noqa: E402
from planning_scenes import planner_scene, servo_scenario  # noqa: E402

from rfgrasp_bt.planning import GBSPPlanner, PlannerConfig  # noqa: E402

EXECUTED = 3
WARM_REPLANS = 3
HORIZON = 10
_PLANNERS: dict[int, GBSPPlanner] = {}


def _planner(regions: int) -> GBSPPlanner:
    if regions not in _PLANNERS:
        _PLANNERS[regions] = GBSPPlanner(PlannerConfig(horizon=HORIZON, max_regions=regions))
    return _PLANNERS[regions]


def build(regions: int, seed: int = 0) -> dict[str, float]:
    """Seconds to build the problem and solver of the shape scene ``seed`` uses (once per process and shape: the
    problem; once per shape after each ``reset``: the solver), as the planner does when it first meets the scene."""
    planner = _planner(regions)
    scene = planner_scene(seed, regions)
    started = time.perf_counter()
    planner._setup(scene.q0, scene.regions, scene.tag, scene.tag, scene.boxes, 0)
    return {"build": time.perf_counter() - started}


def solves(regions: int, seed: int) -> dict[str, list[float]]:
    """One scene: the cold first solve, then the receding-horizon warm re-solves (wall, CPU, cost)."""
    planner = _planner(regions)
    scene = planner_scene(seed, regions)
    planner.reset()  # a new search: fresh solvers, built outside the timed calls
    build(regions, seed)
    keys = ("first", "first_cpu", "first_it", "warm", "warm_cpu", "warm_it", "costs", "gain", "fallbacks")
    out: dict[str, list[float]] = {k: [] for k in keys}
    cpu = time.process_time()
    result = planner.plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    out["first_cpu"].append(time.process_time() - cpu)
    out["first"].append(result.solve_time)
    out["first_it"].append(result.iterations)
    out["costs"].append(result.cost)
    out["gain"].append(1.0 - result.cost / result.seed_cost)
    out["fallbacks"].append(float(result.used_fallback))
    q, elapsed = result.joint_trajectory[EXECUTED], EXECUTED
    for _ in range(WARM_REPLANS):
        cpu = time.process_time()
        result = planner.plan(q, scene.regions, scene.tag, scene.boxes, elapsed_steps=elapsed, executed_steps=EXECUTED)
        out["warm_cpu"].append(time.process_time() - cpu)
        out["warm"].append(result.solve_time)
        out["warm_it"].append(result.iterations)
        out["costs"].append(result.cost)
        out["fallbacks"].append(float(result.used_fallback))
        q, elapsed = result.joint_trajectory[EXECUTED], elapsed + EXECUTED
    return out


def bench_solves(comparison: baseline.Comparison, scenes: int, region_counts: list[int]) -> None:
    med = statistics.median
    with_base = "base" in comparison.workers
    print(f"GBSP planner, T = {HORIZON}, {scenes} scenes, {WARM_REPLANS} warm re-solves each; seconds")
    print("(cpu = process time of the same calls, which other processes on a shared machine do not inflate)")
    if with_base:
        print(
            "(x) = ratio to the baseline commit in this same run; cost / base = the plans' predicted cost over the "
            "baseline's, median [min, max], first solves (the same problems) and warm re-solves (each from its own "
            "executed steps)"
        )
    print(
        f"{'M':>3} {'build':>6} {'first med':>9} {'max':>6} {'cpu med':>14} {'it':>4} {'warm med':>9} {'max':>6} "
        f"{'cpu med':>14} {'it':>4} {'cost cut':>8} {'fallback':>8}"
    )
    for regions in region_counts:
        built = comparison.run("build", regions)
        runs = [comparison.run("solves", regions, seed) for seed in range(scenes)]
        r = {k: [v for run in runs for v in run["now"][k]] for k in runs[0]["now"]}
        b = {k: [v for run in runs for v in run["base"][k]] for k in runs[0]["now"]} if with_base else None
        first_cpu, warm_cpu = med(r["first_cpu"]), med(r["warm_cpu"])
        line = (
            f"{regions:>3} {built['now']['build']:>6.2f} {med(r['first']):>9.3f} {max(r['first']):>6.3f} "
            f"{first_cpu:>7.3f}{baseline.ratio(first_cpu, b and med(b['first_cpu'])):>7} {med(r['first_it']):>4.0f} "
            f"{med(r['warm']):>9.3f} {max(r['warm']):>6.3f} "
            f"{warm_cpu:>7.3f}{baseline.ratio(warm_cpu, b and med(b['warm_cpu'])):>7} {med(r['warm_it']):>4.0f} "
            f"{med(r['gain']):>8.0%} {sum(r['fallbacks']):>8.0f}"
        )
        print(line, flush=True)
        if b is not None:
            ratios = np.array(r["costs"]) / np.array(b["costs"])
            first = ratios[:: WARM_REPLANS + 1]
            warm = np.delete(ratios, np.s_[:: WARM_REPLANS + 1])
            print(
                f"    baseline: first cpu med {med(b['first_cpu']):.3f}, warm cpu med {med(b['warm_cpu']):.3f}, "
                f"first wall med {med(b['first']):.3f}, warm wall med {med(b['warm']):.3f}, "
                f"build {built['base']['build']:.2f}, cost cut {med(b['gain']):.0%}, iterations first "
                f"{med(b['first_it']):.0f} warm {med(b['warm_it']):.0f}",
                flush=True,
            )
            print(
                f"    cost / base: first {np.median(first):.3f} [{first.min():.3f}, {first.max():.3f}], "
                f"warm {np.median(warm):.3f} [{warm.min():.3f}, {warm.max():.3f}]",
                flush=True,
            )


def bench_explorers(scenes: int) -> None:
    from rfgrasp_bt.sim import load_world
    from rfgrasp_bt.skill import SkillContext, Status
    from rfgrasp_bt.skills.servoing import RFVisualServo

    epc = "E200-0000-0001"
    totals = {True: [], False: []}
    print("\nexplorers on pybullet scenes with 3 occlusions (tool-tip travel, sim metric)")
    print(f"{'scene':>6} {'explorer':>10} {'status':>8} {'travel m':>9} {'replans':>8} {'plan s':>7} {'wall s':>7}")
    for seed in range(scenes):
        for rf_bias in (True, False):
            with load_world(servo_scenario(seed, occlusions=3), seed=seed) as world:
                estimate = world.rfid.locate(epc) if rf_bias else None
                skill = RFVisualServo("servo", {"target": estimate, "rf_bias": rf_bias})
                context = SkillContext(world)
                skill.setup(context=context)
                started = time.perf_counter()
                for _ in range(4000):
                    skill.tick_once()
                    if skill.status != Status.RUNNING:
                        break
                    world.step()
                wall = time.perf_counter() - started
                travel = world.metrics()["travelled_distance"]
                metrics = context.metrics.as_dict()
                totals[rf_bias].append(travel)
                name = "RF" if rf_bias else "unbiased"
                print(
                    f"{seed:>6} {name:>10} {skill.status.value:>8} {travel:>9.2f} {metrics.get('replans', 0):>8.0f} "
                    f"{metrics.get('planning_time', 0):>7.2f} {wall:>7.1f}"
                )
    rf, base = np.array(totals[True]), np.array(totals[False])
    print(
        f"median travel: RF {np.median(rf):.2f} m, unbiased {np.median(base):.2f} m; "
        f"total ratio RF/unbiased {rf.sum() / base.sum():.2f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=5)
    parser.add_argument("--explorer-scenes", type=int, default=3)
    parser.add_argument("--no-explorers", action="store_true")
    parser.add_argument("--regions", default="1,3,5", help="comma-separated region counts M to plan for")
    baseline.add_arguments(parser)
    args = parser.parse_args()
    if args.baseline_worker:
        baseline.serve({"build": build, "solves": solves})
        return
    with baseline.Comparison(__file__, args.baseline_ref) as comparison:
        bench_solves(comparison, args.scenes, [int(m) for m in args.regions.split(",")])
    if not args.no_explorers:
        bench_explorers(args.explorer_scenes)


if __name__ == "__main__":
    main()

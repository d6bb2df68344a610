"""Servoing planner figures: time per replan (first and warm re-solve) and both explorers' travel.

    .venv/bin/python benchmarks/bench_planning.py [--scenes 5] [--explorer-scenes 3] [--no-explorers]

Part 1 plans T = 10 steps for M = 1, 3, 5 occluded regions on seeded planner-only scenes
(``tests/planning_scenes.py``): the cold first solve (slope continuation from the seed) and the
receding-horizon warm re-solves (3 steps executed between replans), median and max, wall clock.
Building the problems and one solver per shape (once per process; solvers again per search, about
0.5 s per shape) is reported apart ("build", the three box-count shapes together). Part 2 runs ``rf_visual_servo``
with and without RF on pybullet scenes with 3 occlusions and prints the tool-tip travel of each.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from planning_scenes import planner_scene, servo_scenario  # noqa: E402

from rfgrasp_bt.planning import GBSPPlanner, PlannerConfig  # noqa: E402
from rfgrasp_bt.planning.gbsp import BOX_BUCKETS  # noqa: E402

EXECUTED = 3
WARM_REPLANS = 3


def bench_solves(regions: int, scenes: int, horizon: int = 10) -> dict[str, list[float]]:
    config = PlannerConfig(horizon=horizon, max_regions=regions)
    planner = GBSPPlanner(config)
    buckets = BOX_BUCKETS[:3]  # the box-count shapes these scenes use (up to 8 boxes)
    started = time.perf_counter()
    for boxes in buckets:
        planner._solver(regions, boxes)
    build = time.perf_counter() - started
    keys = ("first", "first_cpu", "first_it", "warm", "warm_cpu", "warm_it", "gain", "fallbacks")
    out: dict[str, list[float]] = {"build": [build], **{k: [] for k in keys}}
    for seed in range(scenes):
        scene = planner_scene(seed, regions)
        planner.reset()  # a new search: fresh solvers, built outside the timed calls
        for boxes in buckets:
            planner._solver(regions, boxes)
        cpu = time.process_time()
        result = planner.plan(scene.q0, scene.regions, scene.tag, scene.boxes)
        out["first_cpu"].append(time.process_time() - cpu)
        out["first"].append(result.solve_time)
        out["first_it"].append(result.iterations)
        out["gain"].append(1.0 - result.cost / result.seed_cost)
        out["fallbacks"].append(float(result.used_fallback))
        q, elapsed = result.joint_trajectory[EXECUTED], EXECUTED
        for _ in range(WARM_REPLANS):
            cpu = time.process_time()
            result = planner.plan(
                q, scene.regions, scene.tag, scene.boxes, elapsed_steps=elapsed, executed_steps=EXECUTED
            )
            out["warm_cpu"].append(time.process_time() - cpu)
            out["warm"].append(result.solve_time)
            out["warm_it"].append(result.iterations)
            out["fallbacks"].append(float(result.used_fallback))
            q, elapsed = result.joint_trajectory[EXECUTED], elapsed + EXECUTED
    return out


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
    args = parser.parse_args()
    print(f"GBSP planner, T = 10, {args.scenes} scenes, {WARM_REPLANS} warm re-solves each; seconds, wall clock")
    print("(cpu = process time of the same calls, which other processes on a shared machine do not inflate)")
    print(
        f"{'M':>3} {'build':>6} {'first med':>9} {'max':>6} {'cpu med':>7} {'it':>4} {'warm med':>9} {'max':>6} "
        f"{'cpu med':>7} {'it':>4} {'cost cut':>8} {'fallback':>8}"
    )
    med = statistics.median
    for regions in (1, 3, 5):
        r = bench_solves(regions, args.scenes)
        print(
            f"{regions:>3} {r['build'][0]:>6.2f} {med(r['first']):>9.3f} {max(r['first']):>6.3f} "
            f"{med(r['first_cpu']):>7.3f} {med(r['first_it']):>4.0f} {med(r['warm']):>9.3f} {max(r['warm']):>6.3f} "
            f"{med(r['warm_cpu']):>7.3f} {med(r['warm_it']):>4.0f} {med(r['gain']):>8.0%} {sum(r['fallbacks']):>8.0f}"
        )
    if not args.no_explorers:
        bench_explorers(args.explorer_scenes)


if __name__ == "__main__":
    main()

"""Servoing planner figures: time per replan (first and warm re-solve) and both explorers' travel.

    .venv/bin/python benchmarks/bench_planning.py [--scenes 5] [--explorer-scenes 3] [--no-explorers]

Part 1 plans T = 10 steps for M = 1, 3, 5 occluded regions on seeded planner-only scenes
(``tests/planning_scenes.py``): the cold first solve (slope continuation from the seed) and the
receding-horizon warm re-solves (3 steps executed between replans), median and max, wall clock.
Problem construction (once per shape and process) is reported apart. Part 2 runs ``rf_visual_servo``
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

EXECUTED = 3
WARM_REPLANS = 3


def bench_solves(regions: int, scenes: int, horizon: int = 10) -> dict[str, list[float]]:
    config = PlannerConfig(horizon=horizon, max_regions=regions)
    planner = GBSPPlanner(config)
    started = time.perf_counter()
    for boxes in (1, 2, 4, 6):  # the box-count buckets these scenes use
        planner._problem(regions, boxes)
    build = time.perf_counter() - started
    out: dict[str, list[float]] = {"build": [build], "first": [], "warm": [], "first_it": [], "warm_it": [], "gain": []}
    for seed in range(scenes):
        scene = planner_scene(seed, regions)
        planner.reset()
        result = planner.plan(scene.q0, scene.regions, scene.tag, scene.boxes)
        out["first"].append(result.solve_time)
        out["first_it"].append(result.iterations)
        out["gain"].append(1.0 - result.cost / result.seed_cost)
        q, elapsed = result.joint_trajectory[EXECUTED], EXECUTED
        for _ in range(WARM_REPLANS):
            result = planner.plan(
                q, scene.regions, scene.tag, scene.boxes, elapsed_steps=elapsed, executed_steps=EXECUTED
            )
            out["warm"].append(result.solve_time)
            out["warm_it"].append(result.iterations)
            q, elapsed = result.joint_trajectory[EXECUTED], elapsed + EXECUTED
    return out


def bench_explorers(scenes: int) -> None:
    from rfgrasp_bt.sim import load_world
    from rfgrasp_bt.skills.servoing import RFVisualServo

    from rfgrasp_bt.skill import SkillContext, Status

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
    print(f"GBSP planner, T = 10, {args.scenes} scenes, {WARM_REPLANS} warm re-solves each (wall clock, s)")
    print(
        f"{'M':>3} {'build':>7} {'first med':>10} {'first max':>10} {'it':>5} {'warm med':>9} {'warm max':>9} "
        f"{'it':>5} {'cost cut':>9}"
    )
    for regions in (1, 3, 5):
        r = bench_solves(regions, args.scenes)
        print(
            f"{regions:>3} {r['build'][0]:>7.2f} {statistics.median(r['first']):>10.3f} {max(r['first']):>10.3f} "
            f"{statistics.median(r['first_it']):>5.0f} {statistics.median(r['warm']):>9.3f} {max(r['warm']):>9.3f} "
            f"{statistics.median(r['warm_it']):>5.0f} {statistics.median(r['gain']):>9.0%}"
        )
    if not args.no_explorers:
        bench_explorers(args.explorer_scenes)


if __name__ == "__main__":
    main()

"""The four task trees, their scenarios, and how each task's outcome is judged from the world's ground truth.

Shared by the end-to-end tests (tests/test_tasks_e2e.py, tests/test_run_view.py) and
benchmarks/bench_tasks.py. The tree's
own status is reported but never trusted: a task is complete when the simulator says the target is
lifted (and, for a cover, that the cover no longer lies over the target), or that every target of
the sorting task is inside the bin.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from rfgrasp_bt import yamlpos
from rfgrasp_bt.runtime import RunLimits, run_tree
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.viz.logger import NULL_LOGGER, RerunLogger

ROOT = Path(__file__).resolve().parents[1]

#: Far above what any task needs (the sorting task runs about a minute of simulated time per item).
LIMITS = RunLimits(max_ticks=40_000, max_sim_time=1500.0, max_wall_time=1500.0)

#: A cover counts as moved aside when none of its parts lies within this xy distance of the target.
COVER_CLEARANCE = 0.10


@dataclass(frozen=True)
class Task:
    tree: Path
    scenario: Path
    judge: Callable[[Any, list[str], dict[str, Any]], tuple[bool, str]]


def _target_lifted(world: Any, targets: list[str], start: dict[str, Any]) -> tuple[bool, str]:
    lifted = world.ground_truth.is_lifted(targets[0])
    return lifted, f"target {targets[0]} {'lifted' if lifted else 'not lifted'}"


def _cover_aside_and_target_lifted(world: Any, targets: list[str], start: dict[str, Any]) -> tuple[bool, str]:
    lifted, why = _target_lifted(world, targets, start)
    target_xy = start["tag_positions"][targets[0]][:2]
    covers = world.ground_truth.cover_poses()
    nearest = min(
        (float(np.linalg.norm(pose[:2, 3] - target_xy)) for parts in covers.values() for pose in parts),
        default=float("inf"),
    )
    aside = nearest > COVER_CLEARANCE
    return lifted and aside, f"{why}; nearest cover part {nearest:.2f} m from where the target was"


def _all_in_bin(world: Any, targets: list[str], start: dict[str, Any]) -> tuple[bool, str]:
    """Every target in the bin, and no tag of another class in it."""
    in_bin = {epc for epc in start["tag_positions"] if world.ground_truth.in_place(epc, "bin")}
    outside, intruders = sorted(set(targets) - in_bin), sorted(in_bin - set(targets))
    why = f"{len(targets) - len(outside)}/{len(targets)} targets in the bin"
    why += f" (outside: {', '.join(outside)})" if outside else ""
    why += f" (not of the class: {', '.join(intruders)})" if intruders else ""
    return not outside and not intruders, why


TASKS: dict[str, Task] = {
    "single_target": Task(ROOT / "trees/single_target.yaml", ROOT / "sim/scenarios/single_target.yaml", _target_lifted),
    "soft_cover": Task(
        ROOT / "trees/soft_cover.yaml", ROOT / "sim/scenarios/soft_cover.yaml", _cover_aside_and_target_lifted
    ),
    "multi_pile": Task(ROOT / "trees/multi_pile.yaml", ROOT / "sim/scenarios/multi_pile.yaml", _target_lifted),
    "prioritized_sorting": Task(
        ROOT / "trees/prioritized_sorting.yaml", ROOT / "sim/scenarios/prioritized_sorting.yaml", _all_in_bin
    ),
}


def scenario_targets(scenario: Path) -> list[str]:
    """The scenario's ``targets:`` (the tags the task is about), as the scenario file declares them."""
    return [str(t) for t in yamlpos.load(scenario).get("targets", [])]


def run_task(
    task: str, seed: int, parameters: dict[str, Any] | None = None, logger: RerunLogger = NULL_LOGGER
) -> dict[str, Any]:
    """Run one task tree on its scenario with a seed; the outcome as the ground truth judges it."""
    spec = TASKS[task]
    targets = scenario_targets(spec.scenario)
    overrides = dict(parameters or {})
    if task != "prioritized_sorting":
        overrides.setdefault("target", targets[0])
    world = load_world(spec.scenario, seed=seed, logger=logger)
    try:
        start = {"tag_positions": world.ground_truth.tag_positions()}
        result = run_tree(spec.tree, world, parameters=overrides, limits=LIMITS, logger=logger)
        completed, why = spec.judge(world, targets, start)
    finally:
        world.close()
    failure = result.failure or result.stopped_at
    return {
        "completed": completed,
        "judged": why,
        "status": result.status,
        "travelled_distance": float(result.metrics.get("travelled_distance", 0.0)),
        "grasp_attempts": float(result.metrics.get("grasp_attempts", 0.0)),
        "exploration_distance": float(result.metrics.get("exploration_distance", 0.0)),
        "ticks": result.ticks,
        "sim_time": result.sim_time,
        "failure": f"{failure.path}: {failure.message}" if failure else "",
    }


@cache
def recorded_task(task: str, directory: Path) -> tuple[dict[str, Any], Path]:
    """``run_task(task, seed=0)`` recorded to ``directory/TASK.rrd``, run once per test session.

    The end-to-end test judges the outcome and the viewer tests read the recording of the same run, so
    each task tree runs once.
    """
    path = directory / f"{task}.rrd"
    logger = RerunLogger.to_file(path)
    try:
        outcome = run_task(task, seed=0, logger=logger)
    finally:
        logger.close()
    return outcome, path

"""Run one trial: a pure, seeded function of its :class:`TrialSpec`.

``run_trial`` is what every executor calls, in whatever process or Ray worker it lands on. Torch is
pinned to one thread inside the trial so that floating-point reductions, and so the results, do not
depend on how many trials share the machine. A trial that raises is still a finished trial: its result
says ``status: ERROR`` and why, so one bad seed does not stop a sweep.
"""

from __future__ import annotations

import hashlib
import re
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .spec import TrialResult, TrialSpec

if TYPE_CHECKING:
    from ..tree import TreeDocument

__all__ = ["run_trial", "recording_name", "trial_scenario", "tree_parameters"]


def recording_name(spec: TrialSpec) -> str:
    """Where ``--record`` puts this trial's rerun recording, relative to the output folder."""
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", spec.trial_id)
    return f"recordings/{safe}.rrd"


def run_trial(spec: TrialSpec | dict[str, Any], out_dir: str | None = None, record: bool = False) -> TrialResult:
    """Run ``spec``; with ``record``, save its rerun recording under ``out_dir``."""
    if isinstance(spec, dict):
        spec = TrialSpec.from_dict(spec)
    recording = recording_name(spec) if record and out_dir is not None else None
    start = time.perf_counter()
    try:
        if spec.kind == "synthetic":
            return _synthetic_trial(spec, start)
        if spec.kind == "tree":
            record_path = str(Path(out_dir) / recording) if recording and out_dir is not None else None
            return _tree_trial(spec, start, record_path, recording)
        raise ValueError(f"unknown trial kind {spec.kind!r}")
    except Exception as exc:  # noqa: BLE001 - a crashed trial is recorded, the sweep goes on
        where = traceback.extract_tb(exc.__traceback__)[-1]
        failure = f"{type(exc).__name__}: {exc} (at {Path(where.filename).name}:{where.lineno})"
        return _result(spec, start, completed=False, status="ERROR", failure=failure, recording=recording)


def _result(spec: TrialSpec, start: float, **values: Any) -> TrialResult:
    defaults: dict[str, Any] = {
        "travelled_distance": 0.0,
        "exploration_distance": 0.0,
        "exploration_succeeded": False,
        "grasp_attempts": 0,
        "grasp_successes": 0,
        "replans": 0,
        "ticks": 0,
        "sim_time": 0.0,
        "planning_time": 0.0,
        "failure": None,
        "recording": None,
    }
    defaults.update(values)
    return TrialResult(trial_id=spec.trial_id, spec=spec.to_dict(), wall_time=time.perf_counter() - start, **defaults)


def _judge(
    spec: TrialSpec, goal_reached: bool, grasp_attempts: int, exploration_distance: float
) -> tuple[bool, str | None]:
    """Completion as the paper defines it, and the reason when it is not met."""
    max_attempts = int(spec.limits.get("max_grasp_attempts", 10))
    budget = float(spec.limits.get("exploration_budget", 5.0))
    if exploration_distance > budget:
        return False, f"exploration travelled {exploration_distance:.2f} m, over the {budget:g} m budget"
    if grasp_attempts > max_attempts:
        return False, f"{grasp_attempts} grasp attempts, over the limit of {max_attempts}"
    if not goal_reached:
        return False, None
    return True, None


# The synthetic kind -------------------------------------------------------------------------------


def _synthetic_trial(spec: TrialSpec, start: float) -> TrialResult:
    """A tiny deterministic trial for testing the harness (not a simulation of anything).

    Parameters: ``grasp_success`` (probability per attempt), ``distance_per_occlusion`` (m),
    ``delay`` (s of sleep, to make sweeps slow enough to interrupt in tests), ``crash`` (raise).
    """
    params = spec.parameters
    key = f"{spec.system}|{spec.scenario_name}|{spec.seed}".encode()
    rng = np.random.default_rng(int.from_bytes(hashlib.sha256(key).digest()[:8], "little"))
    if params.get("delay"):
        time.sleep(float(params["delay"]))
    if params.get("crash"):
        raise RuntimeError("synthetic crash requested")
    occlusions = (spec.occlusions_distractors or (1, 0))[0]
    exploration = 0.5 + float(params.get("distance_per_occlusion", 0.4)) * occlusions * rng.uniform(0.5, 1.5)
    p_grasp = float(params.get("grasp_success", 0.8))
    attempts, successes = 0, 0
    while attempts < 12 and successes == 0:
        attempts += 1
        successes += int(rng.random() < p_grasp)
    travelled = exploration + 0.3 * attempts
    completed, reason = _judge(spec, successes > 0, attempts, exploration)
    return _result(
        spec,
        start,
        completed=completed,
        status="SUCCESS" if completed else "FAILURE",
        travelled_distance=round(travelled, 6),
        exploration_distance=round(exploration, 6),
        exploration_succeeded=exploration <= float(spec.limits.get("exploration_budget", 5.0)),
        grasp_attempts=attempts,
        grasp_successes=successes,
        replans=int(rng.integers(0, 3)),
        ticks=int(100 * travelled),
        sim_time=round(travelled / 0.25, 6),
        planning_time=0.0,
        failure=reason or (None if completed else "target not grasped"),
    )


# The tree kind ------------------------------------------------------------------------------------


#: Metrics the skills report (``SkillContext.metrics``) that the harness reads, beside the world's
#: ``travelled_distance``. Missing ones fall back as :func:`_tree_trial` describes.
EXPLORATION_DISTANCE = "exploration_distance"
EXPLORATION_SUCCEEDED = "exploration_succeeded"
PLANNING_TIME = "planning_time"
REPLANS = "replans"
#: ``grasp_failures/<why>``: grasps that held nothing, by why, and ``grasp_failures/refused``.
GRASP_FAILURES = "grasp_failures"
#: ``TaskLimits`` fields handed to a tree as parameters of the same name when it declares them (the trees
#: count grasp attempts per item, the limits per trial, so ``max_grasp_attempts`` stays the tree's own).
TREE_LIMITS = ("exploration_budget",)


def _tree_trial(spec: TrialSpec, start: float, record_path: str | None, recording: str | None) -> TrialResult:
    """Build the seeded world, run the tree on it, and judge the outcome from the world's ground truth.

    The target is the tree's ``target`` parameter, which defaults to the scenario's first target.
    Without an ``exploration_distance`` metric from the skills, the whole travelled distance is
    counted against the exploration budget (stricter than the paper); without an
    ``exploration_succeeded`` metric, exploration succeeded when grasping began within the budget.
    """
    import torch

    from ..realtime import run_tree_realtime
    from ..runtime import RunLimits, run_tree
    from ..sim import load_world
    from ..tree import load_tree
    from ..viz.blueprint import default_blueprint
    from ..viz.logger import NULL_LOGGER, RerunLogger
    from .suite import project_path

    torch.set_num_threads(1)
    if spec.tree is None:
        raise ValueError("a tree trial needs a tree")
    document = load_tree(project_path(spec.tree))
    logger = RerunLogger.to_file(record_path, default_blueprint()) if record_path else NULL_LOGGER
    scenario = trial_scenario(spec)
    scene_info = dict(scenario.get("generated", {})) if isinstance(scenario, dict) else {}
    world = load_world(scenario, seed=spec.seed, logger=logger)
    try:
        targets = list(world.spec.targets)
        parameters = tree_parameters(spec, document, targets)
        if spec.realtime:
            run = run_tree_realtime(
                document, world, parameters=parameters, limits=RunLimits(**spec.run_limits), logger=logger
            )
        else:
            run = run_tree(document, world, parameters, RunLimits(**spec.run_limits), logger)
        truth = world.ground_truth
        if spec.success == "targets_in_place":
            bins = [b.name for b in world.spec.bins]
            goal = bool(targets) and all(any(truth.in_place(epc, b) for b in bins) for epc in targets)
        else:
            target = str(run.parameters.get("target", targets[0] if targets else ""))
            goal = truth.is_lifted(target)
    finally:
        world.close()
        logger.close()
    metrics = run.metrics
    travelled = float(metrics.get("travelled_distance", 0.0))
    attempts = int(metrics.get("grasp_attempts", 0))
    exploration = float(metrics.get(EXPLORATION_DISTANCE, travelled))
    budget = float(spec.limits.get("exploration_budget", 5.0))
    explored = bool(metrics.get(EXPLORATION_SUCCEEDED, attempts > 0 and exploration <= budget))
    completed, reason = _judge(spec, goal, attempts, exploration)
    if reason is None and not completed:
        reason = _run_failure(run) or "the tree ended without the goal reached in the world"
    return _result(
        spec,
        start,
        completed=completed,
        status=run.status,
        travelled_distance=round(travelled, 6),
        exploration_distance=round(exploration, 6),
        exploration_succeeded=explored,
        grasp_attempts=attempts,
        grasp_successes=int(metrics.get("grasp_successes", 0)),
        replans=int(metrics.get(REPLANS, 0)),
        ticks=run.ticks,
        sim_time=round(run.sim_time, 6),
        planning_time=float(metrics.get(PLANNING_TIME, 0.0)),
        failure=reason,
        recording=recording,
        collisions=int(metrics.get("collisions", 0)),
        cover_touches=int(metrics.get("cover_touches", 0)),
        grasp_failures={
            key.partition("/")[2]: int(value) for key, value in metrics.items() if key.startswith(f"{GRASP_FAILURES}/")
        },
        skill_exceptions=int(metrics.get("skill_exceptions", 0)),
        scene=scene_info,
        tick_latency_p99=metrics.get("tick_latency_p99"),
        tick_latency_max=metrics.get("tick_latency_max"),
    )


def tree_parameters(spec: TrialSpec, document: TreeDocument, targets: list[str]) -> dict[str, Any]:
    """The parameters a trial hands its tree: the spec's, the scenario's first target where the tree takes a
    ``target``, and the completion limits the tree declares (so the robot stops where the judge does)."""
    parameters = dict(spec.parameters)
    if "target" in document.parameters and "target" not in parameters and targets:
        parameters["target"] = targets[0]
    for key in TREE_LIMITS:
        if key in document.parameters and key not in parameters and key in spec.limits:
            parameters[key] = spec.limits[key]
    return parameters


def trial_scenario(spec: TrialSpec) -> Any:
    """The scenario ``load_world`` takes: a generated dict or a file path."""
    from .suite import project_path

    if "generate" in spec.scenario:
        from ..sim.scenarios import generate, generate_stress  # type: ignore[import-not-found]

        options = spec.scenario["generate"]
        if "stress" in options:
            return generate_stress(options["stress"], seed=spec.seed)
        return generate(**options, seed=spec.seed)
    return str(project_path(spec.scenario["file"]))


def _run_failure(run: Any) -> str | None:
    """The runtime's account of why a run stopped, in one line."""
    if run.failure is not None:
        return f"{run.status} at {run.failure.path}: {run.failure.message}"
    if run.stopped_at is not None:
        return f"{run.status} ({run.limit}) at {run.stopped_at.path}: {run.stopped_at.message}"
    return None

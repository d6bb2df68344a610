"""Which leaf of the tree was running when each contact of a bench trial began.

    .venv/bin/python scripts/trace_contacts.py RESULTS.jsonl SCENARIO SEED [--system rfgrasp] [--leaves]

Reruns the trial from its spec in a bench's ``results.jsonl`` (a lock-step trial is a function of its spec,
so the rerun meets the same contacts) and prints a line per contact the world counts (a robot link other
than the fingers on an item touching something but a soft cover: ``SimWorld.ground_truth.collision_log``), with
the running leaf and its feedback, then the run's end status and contact count beside the recorded one. ``--covers``
also prints each cover touch (``cover_touch_log``: a link other than the fingers on a soft cover). ``--leaves``
also prints every leaf's SUCCESS or FAILURE as it ends, with its feedback: the trial's story, skill by skill.
"""

from __future__ import annotations

import argparse
import sys

import py_trees
import torch

from rfgrasp_bt.errors import EXIT_BAD_INPUT, InputError
from rfgrasp_bt.eval.spec import TrialResult
from rfgrasp_bt.eval.store import ResultStore
from rfgrasp_bt.eval.suite import project_path
from rfgrasp_bt.eval.trial import tree_parameters, trial_scenario
from rfgrasp_bt.runtime import RunLimits, run_tree
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.tree import load_tree


def _recorded(path: str, scenario: str, seed: int, system: str | None) -> TrialResult:
    for result in ResultStore(path).results().values():
        spec = result.spec
        if spec["scenario_name"] == scenario and spec["seed"] == seed and system in (None, spec["system"]):
            return result
    sys.exit(f"{path}: no trial of scenario {scenario!r}, seed {seed}" + (f", system {system!r}" if system else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results")
    parser.add_argument("scenario")
    parser.add_argument("seed", type=int)
    parser.add_argument("--system", help="the system's key in the suite (rfgrasp, baseline); default: the first")
    parser.add_argument("--leaves", action="store_true", help="also print each leaf's result as it ends")
    parser.add_argument("--covers", action="store_true", help="also print each touch of a soft cover")
    args = parser.parse_args()
    try:
        recorded = _recorded(args.results, args.scenario, args.seed, args.system)
    except InputError as exc:
        sys.stderr.write(f"{exc}\n")
        sys.exit(EXIT_BAD_INPUT)
    spec = recorded.trial_spec
    if spec.tree is None:
        sys.exit(f"{args.results}: {recorded.trial_id} is a synthetic trial: no tree to rerun")
    torch.set_num_threads(1)  # as in a bench trial: the same reductions, the same run
    document = load_tree(project_path(spec.tree))
    world = load_world(trial_scenario(spec), seed=spec.seed)
    log = world.ground_truth.collision_log
    touches = world.ground_truth.cover_touch_log
    reported = reported_touches = 0
    statuses: dict[int, py_trees.common.Status] = {}
    ended = (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE)

    def on_tick(root: py_trees.behaviour.Behaviour, tick: int) -> None:
        nonlocal reported, reported_touches
        leaves = [b for b in root.iterate() if not b.children]
        for leaf in leaves if args.leaves else ():
            if statuses.get(id(leaf)) != leaf.status and leaf.status in ended:
                print(f"tick {tick} {leaf.name} {leaf.status.value}: {leaf.feedback_message}")
            statuses[id(leaf)] = leaf.status
        running = [b for b in leaves if b.status == py_trees.common.Status.RUNNING]
        leaf = running[0] if running else None
        doing = f"{leaf.name}: {leaf.feedback_message}" if leaf is not None else "(no leaf running)"
        for time, link, body in log[reported:]:
            print(f"tick {tick} t={time:.2f} s  {link} on {body}  during {doing}")
        for time, link, body in touches[reported_touches:] if args.covers else ():
            print(f"tick {tick} t={time:.2f} s  {link} touches {body} (a cover)  during {doing}")
        reported, reported_touches = len(log), len(touches)

    try:
        run = run_tree(
            document,
            world,
            tree_parameters(spec, document, list(world.spec.targets)),
            RunLimits(**spec.run_limits),
            on_tick=on_tick,
        )
    finally:
        world.close()
    print(
        f"{run.status}, {len(log)} contacts, {len(touches)} cover touches "
        f"(recorded: {recorded.status}, {recorded.collisions} contacts, {recorded.cover_touches} cover touches)"
    )


if __name__ == "__main__":
    main()

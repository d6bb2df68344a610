"""Real-time mode: tick latency while GBSP plans in the worker, and lock-step against real-time outcomes.

    .venv/bin/python benchmarks/bench_realtime.py [--seeds 3] [--occlusions 1] [--distractors 1]

Each seed is one scene of the paper's grid (``rfgrasp_bt.sim.scenarios.generate``: a start view that
does not show the target), run with ``trees/single_target.yaml`` twice: lock-step (``run_tree``:
the world waits for every solve) and real-time (``run_tree_realtime`` at the world's 20 Hz: the
simulator advances with the wall clock, the GBSP solve runs in the worker while the servo stays
RUNNING). Printed per run: outcome, exploration and total tool travel, simulated time, replans; for
real-time runs the tick latency (wall time of one tick: tree tick and logging, from the end of one
world advance to the start of the next) at p50 / p99 / max over all ticks and over the ticks while a
solve was running in the worker, the ticks that overran the 50 ms period, and the periods the
simulator skipped (a tick longer than ten periods: the world pauses for the rest), and the nodes
(and their feedback) that own the three longest ticks. The GBSP solve, the planner's construction and
the grasp network run in the worker; frame capture with map fusion, the simulated controller's
straight-line IK (a real arm's controller does that itself), the grasp's IK checks and RF reads run
inside their ticks.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from rfgrasp_bt.realtime import Pacer, run_tree_realtime  # noqa: E402
from rfgrasp_bt.runtime import RunLimits, run_tree  # noqa: E402
from rfgrasp_bt.sim import load_world  # noqa: E402
from rfgrasp_bt.sim.scenarios import generate  # noqa: E402
from rfgrasp_bt.skills.servoing import RFVisualServo  # noqa: E402

TREE = ROOT / "trees" / "single_target.yaml"
LIMITS = RunLimits(max_sim_time=600.0)


def _tick_watch() -> tuple[list[bool], list[str], object]:
    """Per tick: whether the servo was planning in the worker, and which node the tick ended in."""
    flags: list[bool] = []
    owners: list[str] = []

    def on_tick(root, tick) -> None:
        servo = next((n for n in root.iterate() if isinstance(n, RFVisualServo)), None)
        flags.append(servo is not None and getattr(servo, "_phase", None) == "planning")
        tip = root.tip()
        owners.append("-" if tip is None else f"{tip.name} ({tip.feedback_message[:32]})")

    return flags, owners, on_tick


def _ms(values: list[float]) -> str:
    if not values:
        return "-"
    v = np.asarray(values) * 1e3
    return f"{np.percentile(v, 50):.1f} / {np.percentile(v, 99):.1f} / {v.max():.1f}"


def run(scene: dict, seed: int, realtime: bool) -> dict:
    world = load_world(scene, seed=seed)
    started = time.perf_counter()
    try:
        slowest: list[str] = []
        if not realtime:
            result = run_tree(TREE, world, limits=LIMITS)
            latencies, planning = [], []
        else:
            flags, owners, on_tick = _tick_watch()
            pacer = Pacer(world)
            result = run_tree_realtime(TREE, world, limits=LIMITS, on_tick=on_tick, pacer=pacer)
            latencies = pacer.stats.latencies  # from the second tick on
            planning = [t for t, busy in zip(latencies, flags[1:], strict=False) if busy]
            ranked = sorted(zip(latencies, owners[1:], strict=False), key=lambda pair: pair[0], reverse=True)
            slowest = [f"{t * 1e3:.0f} ms {owner}" for t, owner in ranked[:3]]
    finally:
        world.close()
    m = result.metrics
    return {
        "status": result.status,
        "explore": m.get("exploration_distance", 0.0),
        "travel": m.get("travelled_distance", 0.0),
        "sim": result.sim_time,
        "wall": time.perf_counter() - started,
        "replans": m.get("replans", 0.0),
        "ticks": result.ticks,
        "all": _ms(latencies),
        "planning": _ms(planning),
        "overruns": m.get("tick_overruns", 0.0),
        "skipped": m.get("skipped_periods", 0.0),
        "slowest": slowest,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--occlusions", type=int, default=1)
    parser.add_argument("--distractors", type=int, default=1)
    args = parser.parse_args()
    print(f"single_target on generate({args.occlusions}, {args.distractors}, seed), lock-step vs real-time (20 Hz)")
    print(
        "seed mode      status   explore(m) travel(m) sim(s) wall(s) replans ticks"
        "  tick ms p50/p99/max (all)  (while planning)  overruns skipped"
    )
    for seed in range(args.seeds):
        scene = generate(args.occlusions, args.distractors, seed=seed)
        for realtime in (False, True):
            r = run(scene, seed, realtime)
            mode = "real-time" if realtime else "lock-step"
            line = (
                f"{seed:>4} {mode:<9} {r['status']:<8} {r['explore']:>10.2f} {r['travel']:>9.2f} {r['sim']:>6.1f} "
                f"{r['wall']:>7.1f} {r['replans']:>7.0f} {r['ticks']:>5}"
            )
            if realtime:
                line += f"  {r['all']:>24}  {r['planning']:>16}  {r['overruns']:>8.0f} {r['skipped']:>7.0f}"
                line += "".join(f"\n       longest tick: {entry}" for entry in r["slowest"])
            print(line, flush=True)


if __name__ == "__main__":
    main()

"""Framework overhead per tick (medians): the tick loop alone, and with the rerun tree view recording.

    .venv/bin/python benchmarks/bench_runtime.py [--repeats 5] [--ticks 2000]

The tree is tests/data/examples/sort_all.yaml (a for_each over a subtree, 11 nodes) made to run
long: ``count`` targets, each picked through the same subtree, on the fake world of the test suite,
so the figures are the framework's cost alone (loading, building, ticking, logging), without any
simulation or skill work.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import py_trees  # noqa: E402
from fake_skills import fake_registry  # noqa: E402
from fakes import ClockWorld  # noqa: E402

from rfgrasp_bt.runtime import RunLimits, run_tree  # noqa: E402
from rfgrasp_bt.tree import build_tree, load_tree  # noqa: E402
from rfgrasp_bt.viz.blueprint import default_blueprint  # noqa: E402
from rfgrasp_bt.viz.logger import RerunLogger  # noqa: E402

TREE = ROOT / "tests" / "data" / "examples" / "sort_all.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--ticks", type=int, default=2000)
    args = parser.parse_args()
    registry = fake_registry()

    load = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        document = load_tree(TREE, registry)
        build_tree(document, {"count": args.ticks})
        load.append(time.perf_counter() - start)

    per_tick: dict[str, list[float]] = {"no logging": [], "tree view (memory sink)": []}
    for _ in range(args.repeats):
        for label in per_tick:
            py_trees.blackboard.Blackboard.clear()
            logger = RerunLogger.disabled()
            if label != "no logging":
                logger, _sink = RerunLogger.in_memory()
                logger.send_blueprint(default_blueprint())
            limits = RunLimits(max_ticks=args.ticks)
            result = run_tree(document, ClockWorld(), parameters={"count": args.ticks}, limits=limits, logger=logger)
            logger.close()
            per_tick[label].append(result.wall_time / result.ticks)

    print(f"load + validate + build {TREE.name}: {statistics.median(load) * 1e3:.2f} ms (median of {args.repeats})")
    for label, values in per_tick.items():
        median = statistics.median(values)
        print(f"per tick, {label}: {median * 1e6:.1f} us ({1 / median:,.0f} ticks/s, median of {args.repeats})")


if __name__ == "__main__":
    main()

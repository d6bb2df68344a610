"""Size of a run's rerun recording per minute of simulated time, for each task tree, and what fills it.

Each task runs once (seed 0) with ``--rerun``'s file logger and its default blueprint, then without
a logger: the table gives the .rrd size, simulated time, MB per simulated minute, the wall time
with and without recording (their ratio is the logging overhead), and the share of each entity
root (uncompressed Arrow bytes read back from the file)::

    .venv/bin/python benchmarks/bench_recording.py
    .venv/bin/python benchmarks/bench_recording.py --tasks soft_cover --seed 1
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import py_trees
import torch
from rerun.chunk import RrdReader

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from task_outcomes import TASKS, run_task  # noqa: E402

from rfgrasp_bt.viz.blueprint import default_blueprint  # noqa: E402
from rfgrasp_bt.viz.logger import RerunLogger  # noqa: E402

ROOTS = ("world", "perception", "plan", "grasp", "tree", "metrics", "rfid")


def _shares(path: Path) -> dict[str, float]:
    sizes: Counter[str] = Counter()
    for chunk in RrdReader(path).stream():
        sizes[chunk.entity_path.strip("/").split("/")[0]] += chunk.to_record_batch().nbytes
    total = sum(sizes.values()) or 1
    return {root: sizes[root] / total for root in ROOTS}


def _timed(task: str, seed: int, logger: RerunLogger | None = None) -> tuple[dict, float]:
    py_trees.blackboard.Blackboard.clear()
    start = time.perf_counter()
    outcome = run_task(task, seed=seed, logger=logger) if logger is not None else run_task(task, seed=seed)
    if logger is not None:
        logger.close()
    return outcome, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    header = (
        "| task | ticks | sim time (s) | .rrd (MB) | MB per sim minute | wall, recording (s) | wall, none (s) | ratio |"
    )
    print(header + " " + " | ".join(f"{root} %" for root in ROOTS) + " |")
    print("|" + "---|" * (8 + len(ROOTS)))
    with tempfile.TemporaryDirectory() as folder:
        for task in args.tasks:
            path = Path(folder) / f"{task}.rrd"
            outcome, recorded = _timed(task, args.seed, RerunLogger.to_file(path, default_blueprint()))
            _, plain = _timed(task, args.seed)
            size = path.stat().st_size / 1e6
            minutes = outcome["sim_time"] / 60.0
            shares = _shares(path)
            print(
                f"| {task} | {outcome['ticks']} | {outcome['sim_time']:.1f} | {size:.1f} | {size / minutes:.1f} | "
                f"{recorded:.1f} | {plain:.1f} | {recorded / plain:.2f} | "
                + " | ".join(f"{100 * shares[root]:.0f}" for root in ROOTS)
                + " |",
                flush=True,
            )


if __name__ == "__main__":
    main()

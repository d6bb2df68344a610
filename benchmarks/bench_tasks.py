"""The four task trees over seeded worlds: completion, travelled distance and grasp attempts per task.

Completion is judged from the simulator's ground truth (the target lifted, every target in the bin),
never from the tree's own status. Prints one row per task with the paper's figures beside it
(Sec. VII-B: soft cover 5/5, 2.68 m +- 0.98; multi-pile 3/3, 4.13 m +- 1.91; sorting 3 objects,
16.18 m). Runs trials one after another (the machine has 2 shared cores)::

    .venv/bin/python benchmarks/bench_tasks.py                # 10 seeds x 4 tasks
    .venv/bin/python benchmarks/bench_tasks.py --seeds 2 --tasks soft_cover --grasp-policy heuristic
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from task_outcomes import TASKS, run_task  # noqa: E402

PAPER = {
    "single_target": "-",
    "soft_cover": "5/5, 2.68 m +- 0.98",
    "multi_pile": "3/3, 4.13 m +- 1.91",
    "prioritized_sorting": "1/1, 16.18 m (3 objects)",
}


def _mean_std(values: list[float]) -> str:
    if not values:
        return "-"
    std = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.mean(values):.2f} +- {std:.2f}"


def main() -> None:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--grasp-policy", default="rf", help="attempt_grasp's policy in every tree (rf, heuristic)")
    parser.add_argument("--jsonl", type=Path, default=None, help="also append one JSON line per trial here")
    args = parser.parse_args()

    rows = []
    for task in args.tasks:
        outcomes = []
        for seed in range(args.seeds):
            start = time.perf_counter()
            outcome = run_task(task, seed, {"grasp_policy": args.grasp_policy})
            outcome["wall_time"] = time.perf_counter() - start
            outcomes.append(outcome)
            print(
                f"{task} seed {seed}: {'done' if outcome['completed'] else 'NOT done'} ({outcome['status']}), "
                f"{outcome['travelled_distance']:.2f} m, {outcome['grasp_attempts']:.0f} grasps, "
                f"{outcome['wall_time']:.0f} s wall{'; ' + outcome['failure'] if outcome['failure'] else ''}",
                flush=True,
            )
            if args.jsonl is not None:
                with args.jsonl.open("a", encoding="utf-8") as out:
                    record = {"task": task, "seed": seed, "grasp_policy": args.grasp_policy, **outcome}
                    out.write(json.dumps(record) + "\n")
        done = [o for o in outcomes if o["completed"]]
        rows.append(
            (
                task,
                f"{len(done)}/{len(outcomes)}",
                _mean_std([o["travelled_distance"] for o in done]),
                _mean_std([o["grasp_attempts"] for o in outcomes]),
                f"{statistics.median(o['wall_time'] for o in outcomes):.0f}",
                PAPER[task],
            )
        )
    header = ("task", "completed", "distance m (completed)", "grasp attempts", "median wall s", "paper")
    print()
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()

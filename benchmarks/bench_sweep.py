"""A suite's wall time on 2 local worker processes and on a two-node Ray cluster on this machine.

The cluster is ``ray.cluster_utils.Cluster``: a head and one worker node of one CPU each, on loopback,
with token authentication, the package shipped as ``py_modules`` as ``rfgrasp bench --ray-address``
does. Both sweeps run the same trials; the script also checks that their outcomes are identical.
Prints each wall time and the ratio::

    .venv/bin/python benchmarks/bench_sweep.py --suite paper --seeds 2
"""

from __future__ import annotations

import argparse
import os
import secrets
import tempfile
import time
from pathlib import Path

from rfgrasp_bt.eval import LocalExecutor, RayExecutor, ResultStore, load_suite, run_suite


def _outcomes(path: Path) -> dict[str, dict]:
    return {trial_id: r.outcome() for trial_id, r in ResultStore(path).results().items()}


def _timed(label: str, sweep) -> tuple[float, Path]:
    start = time.perf_counter()
    outcome = sweep()
    wall = time.perf_counter() - start
    print(f"{label}: {outcome.ran} trials, {outcome.completed} completed, wall time {wall:.0f} s", flush=True)
    return wall, outcome.results_path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="paper")
    parser.add_argument("--seeds", type=int, default=None, help="seeds 0..K-1 instead of the suite's")
    parser.add_argument("--out", default=None, help="keep the two output folders here")
    args = parser.parse_args()
    suite = load_suite(args.suite)
    out = Path(args.out or tempfile.mkdtemp(prefix="bench-sweep-"))
    print(f"suite {suite.name}, {len(suite.trials(args.seeds))} trials, output in {out}", flush=True)

    local_wall, local_results = _timed(
        "2 local workers",
        lambda: run_suite(suite, out / "local", LocalExecutor(2), seeds=args.seeds, progress=False),
    )

    import ray
    from ray.cluster_utils import Cluster

    from rfgrasp_bt.eval.raycluster import LOOPBACK, StagedPackage, require_token_auth

    os.environ.setdefault("RAY_AUTH_TOKEN", secrets.token_hex(16))
    require_token_auth()
    node = {"num_cpus": 1, "include_dashboard": False, "node_ip_address": LOOPBACK}
    started = time.perf_counter()
    cluster = Cluster(initialize_head=True, head_node_args=node)
    cluster.add_node(**node)
    package = StagedPackage()
    try:
        ray.init(
            address=cluster.address, _node_ip_address=LOOPBACK, runtime_env=package.runtime_env(), log_to_driver=False
        )
        print(f"cluster up in {time.perf_counter() - started:.0f} s", flush=True)
        ray_wall, ray_results = _timed(
            "2-node Ray cluster (1 CPU each)",
            lambda: run_suite(suite, out / "ray", RayExecutor(), seeds=args.seeds, progress=False),
        )
    finally:
        ray.shutdown()
        cluster.shutdown()
        package.close()
    same = _outcomes(local_results) == _outcomes(ray_results)
    print(f"cluster / local wall time: {ray_wall / local_wall:.2f}; identical outcomes: {same}")


if __name__ == "__main__":
    main()

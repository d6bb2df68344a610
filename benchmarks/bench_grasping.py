"""Grasping figures on this machine (medians): decision time, update time, training iterations per minute.

    .venv/bin/python benchmarks/bench_grasping.py              # timings
    .venv/bin/python benchmarks/bench_grasping.py --evaluate   # + held-out grasp success of the shipped models

One decision = the 16 rotations of one 11 x 11 cm crop through the network (no simulator). Training
iterations per minute are measured on the real loop (simulated grasp + two SGD steps + logging) over
a few iterations in a temporary folder. Everything runs with one torch thread, as training does.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable

import torch

from rfgrasp_bt.grasping.network import GraspQNetwork, NetworkConfig
from rfgrasp_bt.grasping.replay import GraspObservation
from rfgrasp_bt.grasping.trainer import DQNTrainer


def median_seconds(fn: Callable[[], object], repeats: int, warmup: int = 1) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _observation() -> GraspObservation:
    import numpy as np

    rng = np.random.default_rng(0)
    height = np.zeros((55, 55), np.float32)
    height[20:35, 22:30] = 0.04
    color = rng.integers(0, 255, (55, 55, 3), dtype=np.uint8)
    kernel = np.exp(-((np.arange(55) - 27.0) ** 2)[:, None] / 50 - ((np.arange(55) - 27.0) ** 2)[None] / 50)
    return GraspObservation(color, height, kernel.astype(np.float32))


def bench_networks() -> None:
    obs = _observation()
    for trunk, repeats in (("compact", 7), ("densenet121", 3)):
        torch.manual_seed(0)
        network = GraspQNetwork(NetworkConfig(trunk=trunk))
        trainer = DQNTrainer(network)
        params = sum(p.numel() for p in network.parameters()) / 1e6
        decide = median_seconds(lambda t=trainer: t.q_maps(obs), repeats)
        update = median_seconds(lambda t=trainer: t.step([obs], [(3, 27, 27)], [1.0]), repeats)
        print(
            f"{trunk:12s} {params:6.2f} M params | decision (16 rotations): {decide * 1000:7.1f} ms | "
            f"SGD step (1 rotation): {update * 1000:7.1f} ms | median of {repeats}"
        )


def bench_training(iterations: int) -> None:
    from rfgrasp_bt.grasping.training import TrainingOptions, TrainingRun

    with tempfile.TemporaryDirectory() as folder:
        stamps: list[float] = []
        run = TrainingRun(
            folder,
            TrainingOptions(iterations=iterations, checkpoint_every=iterations),
            on_iteration=lambda row: stamps.append(time.perf_counter()),
        )
        start = time.perf_counter()
        run.run()
    gaps = [b - a for a, b in zip([start, *stamps[:-1]], stamps, strict=True)][1:]  # drop the first (world build)
    print(
        f"training loop (compact, rf, simulated grasps): {60.0 / statistics.median(gaps):5.1f} iterations/min "
        f"(median of {len(gaps)} iterations)"
    )


def bench_evaluation(attempts: int) -> None:
    from rfgrasp_bt.grasping.evaluation import evaluate_policy
    from rfgrasp_bt.grasping.policy import load_policy

    for kind in ("rf", "color", "heuristic"):
        start = time.perf_counter()
        result = evaluate_policy(load_policy(kind), attempts)
        print(
            f"held-out grasp success, policy {kind:9s}: {result.success_rate:5.1%} "
            f"({result.successes}/{result.attempts}; anything lifted {result.lifted}, target lifted "
            f"{result.target_lifted}; {result.scenes} scenes, {result.skipped_scenes} without attention; "
            f"{time.perf_counter() - start:.0f} s)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--training-iterations", type=int, default=6)
    parser.add_argument("--evaluate", action="store_true", help="also measure the shipped models' grasp success")
    parser.add_argument("--attempts", type=int, default=30)
    args = parser.parse_args()
    torch.set_num_threads(1)
    bench_networks()
    bench_training(args.training_iterations)
    if args.evaluate:
        bench_evaluation(args.attempts)


if __name__ == "__main__":
    main()

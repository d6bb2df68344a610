"""Grasping figures on this machine (medians): decision time, update time, training iterations per minute.

    .venv/bin/python benchmarks/bench_grasping.py              # timings
    .venv/bin/python benchmarks/bench_grasping.py --evaluate   # + held-out grasp success of the shipped models
    .venv/bin/python benchmarks/bench_grasping.py --baseline-ref COMMIT --no-training  # decisions before/after

One decision = the 16 rotations of one 11 x 11 cm crop through the network (no simulator); its
multiply-accumulates are counted over the convolutions, and the floor they set is printed at the speed this
core reaches on a large float32 matrix product (the best a convolution lowered to one can do). Training
iterations per minute are measured on the real loop (simulated grasp + two SGD steps + logging) over
a few iterations in a temporary folder. Everything runs with one torch thread, as training does
(``--threads`` changes it for the decision figures). ``--baseline-ref`` measures the networks on an
older commit in the same run (``baseline.py``) and checks that both give the same Q maps.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable

import baseline
import torch

from rfgrasp_bt.grasping.network import GraspQNetwork, NetworkConfig
from rfgrasp_bt.grasping.replay import GraspObservation
from rfgrasp_bt.grasping.trainer import DQNTrainer


def _observation() -> GraspObservation:
    import numpy as np

    rng = np.random.default_rng(0)
    height = np.zeros((55, 55), np.float32)
    height[20:35, 22:30] = 0.04
    color = rng.integers(0, 255, (55, 55, 3), dtype=np.uint8)
    kernel = np.exp(-((np.arange(55) - 27.0) ** 2)[:, None] / 50 - ((np.arange(55) - 27.0) ** 2)[None] / 50)
    return GraspObservation(color, height, kernel.astype(np.float32))


def convolution_macs(network: torch.nn.Module, run: Callable[[], object]) -> int:
    """Multiply-accumulates of the convolutions in one call of ``run`` (forward hooks count each output)."""
    total = 0

    def count(module: torch.nn.Module, inputs: object, output: torch.Tensor) -> None:
        nonlocal total
        assert isinstance(module, torch.nn.Conv2d)
        kernel = module.kernel_size[0] * module.kernel_size[1]
        total += output.numel() * kernel * module.in_channels // module.groups

    hooks = [m.register_forward_hook(count) for m in network.modules() if isinstance(m, torch.nn.Conv2d)]
    try:
        run()
    finally:
        for hook in hooks:
            hook.remove()
    return total


def matmul_gflops(threads: int, size: int = 1024, repeats: int = 5) -> float:
    """float32 GFLOP/s of a ``size``-square matrix product with ``threads`` torch threads (median of ``repeats``)."""
    torch.set_num_threads(threads)
    a, b = torch.randn(size, size), torch.randn(size, size)
    _, cpu = baseline.median_seconds(lambda: a @ b, repeats, warmup=1)
    return 2 * size**3 / cpu / 1e9


def networks(trunk: str, repeats: int, threads: int) -> dict[str, object]:
    """One trunk: decision times (trainer and policy paths), SGD step time, and the Q maps themselves."""
    from types import SimpleNamespace

    from rfgrasp_bt.grasping.policy import GraspPolicy

    torch.set_num_threads(threads)
    obs = _observation()
    torch.manual_seed(0)
    network = GraspQNetwork(NetworkConfig(trunk=trunk))
    trainer = DQNTrainer(network)
    policy = GraspPolicy("rf", network)
    attention = SimpleNamespace(observation=obs)
    q = trainer.q_maps(obs)
    macs = convolution_macs(network, lambda: trainer.q_maps(obs))
    decide_wall, decide_cpu = baseline.median_seconds(lambda: trainer.q_maps(obs), repeats, warmup=1)
    policy_wall, policy_cpu = baseline.median_seconds(lambda: policy.q_maps(attention), repeats, warmup=1)
    update_wall, update_cpu = baseline.median_seconds(
        lambda: trainer.step([obs], [(3, 27, 27)], [1.0]), repeats, warmup=1
    )
    return {
        "params": sum(p.numel() for p in network.parameters()) / 1e6,
        "gmac": macs / 1e9,
        "decide_cpu": decide_cpu,
        "decide_wall": decide_wall,
        "policy_cpu": policy_cpu,
        "policy_wall": policy_wall,
        "update_cpu": update_cpu,
        "update_wall": update_wall,
        "q": q.tolist(),
    }


def bench_networks(comparison: baseline.Comparison, threads: int) -> None:
    import numpy as np

    peak = matmul_gflops(threads)
    print(f"one decision = 16 rotations of one crop; medians, ms; {threads} torch thread(s)")
    print(f"this core, float32 1024^2 matrix product: {peak:.0f} GFLOP/s")
    for trunk, repeats in (("compact", 7), ("densenet121", 3)):
        runs = comparison.run("networks", trunk, repeats, threads)
        now, base = runs["now"], runs.get("base")

        def figure(key: str, now: dict = now, base: dict | None = base) -> str:
            value = now[key] * 1000
            return f"{value:7.1f}{baseline.ratio(value, base and base[key] * 1000):>8}"

        print(
            f"{trunk:12s} {now['params']:6.2f} M params | decision cpu {figure('decide_cpu')} wall "
            f"{figure('decide_wall')} | policy.q_maps cpu {figure('policy_cpu')} | SGD step (1 rotation) cpu "
            f"{figure('update_cpu')} | median of {repeats}"
        )
        floor = 2 * now["gmac"] * 1e9 / (peak * 1e9) * 1000
        print(
            f"{'':12s} {now['gmac']:.2f} GMAC of convolutions per decision: {floor:.0f} ms at the matrix "
            f"product's speed ({100 * floor / (now['decide_cpu'] * 1000):.0f} % of the decision's CPU time)"
        )
        if base is not None:
            q_now, q_base = np.asarray(now["q"], np.float32), np.asarray(base["q"], np.float32)
            print(
                f"{'':12s} baseline decision cpu {base['decide_cpu'] * 1000:.1f} ms wall "
                f"{base['decide_wall'] * 1000:.1f} ms; Q maps allclose to the baseline's: "
                f"{bool(np.allclose(q_now, q_base))} (largest difference {np.abs(q_now - q_base).max():.1e})"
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
    parser.add_argument("--threads", type=int, default=1, help="torch threads for the decision figures")
    parser.add_argument("--no-training", action="store_true", help="skip the training-loop figure")
    baseline.add_arguments(parser)
    args = parser.parse_args()
    if args.baseline_worker:
        baseline.serve({"networks": networks})
        return
    torch.set_num_threads(1)
    with baseline.Comparison(__file__, args.baseline_ref) as comparison:
        bench_networks(comparison, args.threads)
    if not args.no_training:
        bench_training(args.training_iterations)
    if args.evaluate:
        bench_evaluation(args.attempts)


if __name__ == "__main__":
    main()

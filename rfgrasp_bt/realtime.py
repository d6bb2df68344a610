"""The real-time runtime: the tree ticks at a fixed wall-clock rate; long computations run in a worker.

Lock-step mode (:func:`rfgrasp_bt.runtime.run_tree`) waits for every tick, so a 0.3 s GBSP solve
costs no simulated time. A real arm does not wait. :func:`run_tree_realtime` runs the same tree with

- a :class:`Pacer` in place of ``world.step``: after each tick it advances the world to the wall
  clock (a simulator is stepped as many control periods as wall time went by, at most
  ``max_catch_up`` per tick; a hardware world's clock is the wall clock already) and sleeps to the
  next tick's deadline. It records every tick's latency (tree tick and logging, from the end of one
  advance to the start of the next; from the second tick on, the first one's start being unknown);
- an :class:`Offload` worker as the skills' ``offload`` resource: :meth:`SkillContext.compute
  <rfgrasp_bt.skill.SkillContext.compute>` submits a skill's long computation to it (``rf_visual_servo``:
  the planner's construction and the GBSP solve; ``attempt_grasp``: loading the model, the attention
  crop and the network's Q maps) and the node stays RUNNING, polling the future, and can be halted
  meanwhile (the result is then dropped). Without it (lock-step) skills compute in the tick, so
  lock-step results are unchanged.

casadi/IPOPT and torch release the GIL while they compute, so a worker thread suffices
(``benchmarks/bench_realtime.py`` measures the tick latency and which node's ticks are long).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .interfaces import World
from .runtime import RunResult, run_tree
from .skill import OFFLOAD
from .tree import BuiltTree, TreeDocument

__all__ = ["Offload", "Pacer", "TickStats", "run_tree_realtime"]


class Offload:
    """One worker thread for long computations; :meth:`close` waits for the one running, drops the rest."""

    def __init__(self, workers: int = 1) -> None:
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="rfgrasp-compute")

    def submit(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Future[Any]:
        return self._pool.submit(fn, *args, **kwargs)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


@dataclass
class TickStats:
    """Wall-clock figures of a real-time run (seconds)."""

    latencies: list[float] = field(default_factory=list)
    overruns: int = 0
    skipped_periods: int = 0

    def as_metrics(self) -> dict[str, float]:
        if not self.latencies:
            return {}
        values = np.asarray(self.latencies)
        return {
            "tick_latency_p50": float(np.percentile(values, 50)),
            "tick_latency_p99": float(np.percentile(values, 99)),
            "tick_latency_max": float(values.max()),
            "tick_overruns": float(self.overruns),
            "skipped_periods": float(self.skipped_periods),
        }


class Pacer:
    """Advances ``world`` to the wall clock after each tick and sleeps to the next deadline."""

    def __init__(
        self,
        world: World,
        period: float | None = None,
        max_catch_up: int = 10,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.world = world
        self.period = float(period or world.control_period)
        self.max_catch_up = max_catch_up
        self.stats = TickStats()
        self._clock, self._sleep = clock, sleep
        self._wall0 = clock()
        self._sim0 = float(world.sim_time)
        self._tick_started: float | None = None
        self._deadline = self._wall0

    def __call__(self) -> None:
        now = self._clock()
        if self._tick_started is None:  # the first tick's start is unknown (setup ran before it): the clock starts
            self._wall0, self._sim0, self._deadline = now, float(self.world.sim_time), now
        else:
            latency = now - self._tick_started
            self.stats.latencies.append(latency)
            if latency > self.period:
                self.stats.overruns += 1
        target = self._sim0 + (now - self._wall0)
        steps = 0
        while True:  # at least one period per tick; more when wall time ran ahead (compute counted)
            self.world.step()
            steps += 1
            if self.world.sim_time >= target - 1e-9 or steps >= self.max_catch_up:
                break
        behind = target - float(self.world.sim_time)
        if behind > self.period:  # beyond catching up: the world skips that time (it paused meanwhile)
            self.stats.skipped_periods += int(behind / self.period)
            self._sim0 -= behind
        self._deadline += self.period
        now = self._clock()
        if self._deadline > now:
            self._sleep(self._deadline - now)
        else:  # a late tick does not make the following ones rush
            self._deadline = now
        self._tick_started = self._clock()


def run_tree_realtime(
    tree: str | Path | TreeDocument | BuiltTree,
    world: World,
    period: float | None = None,
    pacer: Pacer | None = None,
    **options: Any,
) -> RunResult:
    """:func:`~rfgrasp_bt.runtime.run_tree` at a fixed wall-clock rate (``period``, default the world's).

    ``options`` are ``run_tree``'s (``parameters``, ``limits``, ``logger``, ``registry``, ``on_tick``).
    The result's metrics gain the tick latency figures of :class:`TickStats`; pass a ``pacer`` to keep
    its per-tick latencies.
    """
    pacer = pacer or Pacer(world, period)
    offload = Offload()
    try:
        result = run_tree(tree, world, step=pacer, resources={OFFLOAD: offload}, **options)
    finally:
        offload.close()
    result.metrics.update(pacer.stats.as_metrics())
    return result

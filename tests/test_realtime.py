"""The real-time runtime: fixed-rate pacing, computations in a worker while the node runs, halts that stop the arm.

No timing is asserted beyond "the tree kept ticking while the worker computed" (the figures are
``benchmarks/bench_realtime.py``'s).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from hw_fakes import BEHIND_BOX, fake_cell_world, servo_tree
from py_trees.common import Status

from rfgrasp_bt.realtime import OFFLOAD, Pacer, run_tree_realtime
from rfgrasp_bt.registry import SkillRegistry
from rfgrasp_bt.runtime import RunLimits
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.skill import Skill
from rfgrasp_bt.skills.servoing import RFVisualServo


class ClockWorld:
    """A world whose step adds one control period; the wall clock is the test's."""

    def __init__(self) -> None:
        self.sim_time = 0.0
        self.control_period = 0.05
        self.steps = 0

    def step(self) -> None:
        self.sim_time += self.control_period
        self.steps += 1


def test_the_pacer_keeps_simulated_time_on_the_wall_clock():
    now = [0.0]
    slept: list[float] = []

    def sleep(seconds: float) -> None:
        slept.append(seconds)
        now[0] += seconds

    world = ClockWorld()
    pacer = Pacer(world, clock=lambda: now[0], sleep=sleep)
    now[0] += 3.0  # setup, then the first tick: the clock starts here
    pacer()
    assert world.steps == 1 and slept == [pytest.approx(0.05)] and pacer.stats.latencies == []
    now[0] += 0.01  # a quick tick: one period, then sleep to the deadline
    pacer()
    assert world.steps == 2 and slept[-1] == pytest.approx(0.04)
    now[0] += 0.16  # a slow tick (compute in the tick): the world catches up with the wall clock
    pacer()
    assert world.sim_time == pytest.approx(now[0] - 3.0, abs=0.05)
    assert pacer.stats.overruns == 1
    assert pacer.stats.latencies == [pytest.approx(0.01), pytest.approx(0.16)]
    assert pacer.stats.skipped_periods == 0
    now[0] += 2.0  # far behind (a model loading in the tick): ten periods caught up, the rest skipped
    before = world.steps
    pacer()
    assert world.steps - before == 10 and pacer.stats.skipped_periods == 29
    now[0] += 0.01  # and the next quick tick is one period again, nothing more skipped
    before = world.steps
    pacer()
    assert world.steps - before == 1 and pacer.stats.skipped_periods == 29


class _Compute(Skill):
    """Submits a 0.4 s computation to the worker and stays RUNNING until it is done."""

    NAME = "compute_in_worker"
    ticks_while_computing = 0

    def initialise(self) -> None:
        self._job = self.ctx.resources[OFFLOAD].submit(time.sleep, 0.4)

    def update(self) -> Status:
        if not self._job.done():
            type(self).ticks_while_computing += 1
            return Status.RUNNING
        return Status.SUCCESS


def test_a_node_stays_running_while_its_computation_runs_in_the_worker(tmp_path):
    registry = SkillRegistry()
    registry.register(_Compute)
    tree = tmp_path / "compute.yaml"
    tree.write_text("tree: compute\nroot:\n  compute_in_worker: {}\n")
    world = ClockWorld()
    result = run_tree_realtime(tree, world, registry=registry)
    assert result.status == "SUCCESS"
    assert _Compute.ticks_while_computing >= 3  # the tree ticked on at 20 Hz while the worker slept
    assert {"tick_latency_p50", "tick_latency_p99", "tick_latency_max", "tick_overruns"} <= set(result.metrics)


@pytest.mark.slow
def test_halting_a_running_servo_stops_the_arm(tmp_path):
    """rf_visual_servo in real-time mode on the adapters: interrupted while the arm moves, stopJ is sent."""
    tree = servo_tree(tmp_path)
    world = fake_cell_world(load_world(BEHIND_BOX, seed=0))
    rtde = world.fakes["rtde"]
    seen = {"planning": 0}

    def halt_while_moving(root, tick):
        servo = next(n for n in root.iterate() if isinstance(n, RFVisualServo))
        seen["planning"] += getattr(servo, "_phase", None) == "planning"
        if getattr(servo, "_phase", None) == "move" and not world.robot.motion_done():
            rtde.calls.clear()
            raise KeyboardInterrupt

    try:
        result = run_tree_realtime(tree, world, limits=RunLimits(max_ticks=3000), on_tick=halt_while_moving)
        assert result.status == "INTERRUPTED"
        assert seen["planning"] > 0  # the solve ran in the worker while the node was RUNNING
        assert [name for name, _ in rtde.calls if name.startswith("stop")] == ["stopJ"]
        for _ in range(30):
            world.sim.step()
        held = world.robot.joint_positions()
        for _ in range(10):
            world.sim.step()
        assert np.allclose(world.robot.joint_positions(), held, atol=2e-3)
    finally:
        world.close()

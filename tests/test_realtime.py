"""The real-time runtime: fixed-rate pacing, computations in a worker while the node runs, halts that stop the arm.

No timing is asserted beyond "the tree kept ticking while the worker computed" (the figures are
``benchmarks/bench_realtime.py``'s).
"""

from __future__ import annotations

import sys
import time

import numpy as np
import pytest
from hw_fakes import BEHIND_BOX, fake_cell_world, servo_tree
from py_trees.common import Status

from rfgrasp_bt.realtime import Pacer, run_tree_realtime
from rfgrasp_bt.registry import SkillRegistry
from rfgrasp_bt.runtime import RunLimits, run_tree
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.skill import OFFLOAD, Skill, SkillContext
from rfgrasp_bt.skills.grasping import AttemptGrasp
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


def _servo_motion_while_planning(tmp_path, realtime: bool) -> tuple[int, int]:
    """Run the servo on the behind-the-box scene for three replans: the ticks it spent planning with the
    arm moving, and the replans."""
    world = load_world(BEHIND_BOX, seed=0)
    seen = {"moving": 0, "replans": 0}

    def watch(root, tick):
        servo = next((n for n in root.iterate() if isinstance(n, RFVisualServo)), None)
        if servo is None or not hasattr(servo, "_phase"):
            return
        if servo._phase == "planning" and not world.robot.motion_done():
            seen["moving"] += 1
        if servo._replans > seen["replans"]:
            seen["replans"] = servo._replans
            if servo._replans >= 3:
                raise KeyboardInterrupt

    try:
        run = run_tree_realtime if realtime else run_tree
        run(servo_tree(tmp_path), world, limits=RunLimits(max_ticks=3000), on_tick=watch)
    finally:
        world.close()
    return seen["moving"], seen["replans"]


@pytest.mark.slow
def test_in_real_time_the_arm_goes_on_along_the_old_plan_while_the_next_is_solved(tmp_path):
    moving, replans = _servo_motion_while_planning(tmp_path, realtime=True)
    assert replans >= 2 and moving > 0, "the arm went on to the bridge waypoint while the worker solved"
    moving, replans = _servo_motion_while_planning(tmp_path, realtime=False)
    assert replans >= 2 and moving == 0, "lock-step: the arm stands while it plans (the solve costs no time)"


def test_compute_without_a_worker_runs_at_once_and_hands_back_errors():
    context = SkillContext(world=ClockWorld())
    assert context.compute(divmod, 7, 2).result() == (3, 1)
    failed = context.compute(divmod, 1, 0)
    assert failed.done()
    with pytest.raises(ZeroDivisionError):
        failed.result()


GRASP_TREE = (
    "tree: grasp\nparameters:\n  target: {type: str, default: E200-0000-0001}\nroot:\n  sequence:\n"
    "    memory: true\n    children:\n"
    '      - locate_rfid: {tag: "{target}", estimate: "{estimate}"}\n'
    '      - attempt_grasp: {target: "{estimate}", report: "{grasp_report}"}\n'
)


def _grasp_feedback(tmp_path, realtime: bool, halt_when: str | None = None) -> tuple[str, list[str], list[str]]:
    """Run locate_rfid then attempt_grasp; return the status, the grasp node's feedback per tick, and
    the arm's motion commands (halting when its feedback starts with ``halt_when``, else once the grasp
    primitive runs)."""
    tree = tmp_path / "grasp.yaml"
    tree.write_text(GRASP_TREE)
    world = load_world(BEHIND_BOX, seed=0)
    feedback: list[str] = []
    commands: list[str] = []
    for name in ("command_joints", "command_tool_pose", "command_gripper"):
        command = getattr(world.robot, name)

        def recording(*args, _command=command, _name=name, **kwargs):
            commands.append(_name)
            return _command(*args, **kwargs)

        setattr(world.robot, name, recording)

    def on_tick(root, tick) -> None:
        grasp = next(n for n in root.iterate() if isinstance(n, AttemptGrasp))
        feedback.append(grasp.feedback_message)
        if halt_when and grasp.feedback_message.startswith(halt_when):
            raise KeyboardInterrupt
        if grasp.feedback_message.startswith("grasp: "):  # the primitive runs: the decision is made
            raise KeyboardInterrupt

    try:
        run = run_tree_realtime if realtime else run_tree
        result = run(tree, world, limits=RunLimits(max_ticks=400), on_tick=on_tick)
    finally:
        world.close()
    return result.status, feedback, commands


def test_the_grasp_decision_runs_in_the_worker_in_real_time_mode(tmp_path):
    status, feedback, commands = _grasp_feedback(tmp_path, realtime=True)
    deciding = [f for f in feedback if f == "deciding the grasp (in the worker)"]
    assert status == "INTERRUPTED" and deciding  # the tree ticked on while the network ran
    assert any(f.startswith("grasping at") for f in feedback) and commands  # then the decision was taken


def test_lock_step_decides_the_grasp_within_one_tick(tmp_path):
    status, feedback, _ = _grasp_feedback(tmp_path, realtime=False)
    assert status == "INTERRUPTED"
    assert "deciding the grasp (in the worker)" not in feedback
    assert any(f.startswith("grasping at") for f in feedback)


def test_halting_a_grasp_while_it_decides_drops_the_decision(tmp_path):
    status, feedback, commands = _grasp_feedback(tmp_path, realtime=True, halt_when="deciding the grasp")
    assert status == "INTERRUPTED"
    assert not any(f.startswith("grasping at") for f in feedback) and commands == []


class _Heavy(Skill):
    """Declares a lazily imported module for a real-time run to import at setup."""

    NAME = "uses_a_heavy_module"
    PRELOAD = ("rt_preload_probe",)
    imported_at_first_tick: bool | None = None

    def update(self) -> Status:
        type(self).imported_at_first_tick = "rt_preload_probe" in sys.modules
        return Status.SUCCESS


@pytest.mark.parametrize("realtime", [True, False])
def test_a_real_time_run_imports_the_skills_heavy_modules_before_its_clock_starts(tmp_path, monkeypatch, realtime):
    (tmp_path / "rt_preload_probe.py").write_text("LOADED = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "rt_preload_probe", raising=False)
    registry = SkillRegistry()
    registry.register(_Heavy)
    tree = tmp_path / "heavy.yaml"
    tree.write_text("tree: heavy\nroot:\n  uses_a_heavy_module: {}\n")
    run = run_tree_realtime if realtime else run_tree
    assert run(tree, ClockWorld(), registry=registry).status == "SUCCESS"
    assert _Heavy.imported_at_first_tick is realtime  # lock-step runs stay lazy
    sys.modules.pop("rt_preload_probe", None)

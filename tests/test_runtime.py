"""run_tree: statuses, limits, failure reports, metrics, Ctrl-C, repeated runs."""

from __future__ import annotations

import json
import sys

import pytest
from fakes import ClockWorld

from rfgrasp_bt.runtime import RunLimits, WorldUnavailable, make_world, run_tree
from rfgrasp_bt.skill import Skill, Status
from rfgrasp_bt.tree import build_tree, load_tree

RETRIEVE = "examples/retrieve.yaml"


def test_a_successful_run_reports_ticks_times_and_merged_metrics(data_dir, registry) -> None:
    world = ClockWorld(control_period=0.1)
    result = run_tree(load_tree(data_dir / RETRIEVE, registry), world)
    assert result.status == "SUCCESS" and result.succeeded
    # locate (1 tick), then attempt 1: 2 ticks to flaky's failure, attempt 2, attempt 3 succeeds
    assert result.ticks == 6
    assert world.steps == 5 and result.sim_time == pytest.approx(0.5)
    assert result.metrics == {"travelled_distance": 2.5, "collisions": 0.0, "fake_ticks": 6.0, "flaky_runs": 3.0}
    assert result.failure is None and result.limit is None
    assert result.parameters == {"target": "target-0", "max_attempts": 3}
    assert world.records == [("picked", "estimate-of-target-0")]


def test_a_failure_names_the_deepest_failing_node_and_its_message(data_dir, registry) -> None:
    result = run_tree(load_tree(data_dir / RETRIEVE, registry), ClockWorld(), parameters={"max_attempts": 2})
    assert result.status == "FAILURE"
    assert result.failure is not None
    assert result.failure.path == "retrieve target/retry/attempt/flaky"
    assert result.failure.type == "Flaky" and result.failure.message == "run 2 failed"
    assert "failed at: retrieve target/retry/attempt/flaky [Flaky]" in result.summary()


@pytest.mark.parametrize(
    ("limits", "reason", "ticks"),
    [
        (RunLimits(max_ticks=7), "max_ticks 7 reached", 7),
        (RunLimits(max_ticks=None, max_sim_time=1.0), "max_sim_time 1 s reached", 10),
        (RunLimits(max_ticks=None, max_wall_time=0.05), "max_wall_time 0.05 s reached", None),
    ],
)
def test_limits_end_the_run_and_stop_the_running_skill(write_tree, registry, limits, reason, ticks) -> None:
    document = load_tree(write_tree("tree: t\nroot:\n  wait_sim: {name: forever, seconds: 1000000.0}\n"), registry)
    world = ClockWorld()
    result = run_tree(document, world, limits=limits)
    assert result.status == "LIMIT" and result.limit == reason
    if ticks is not None:
        assert result.ticks == ticks
    assert result.stopped_at is not None and result.stopped_at.path == "forever"
    assert result.stopped_at.message == "waiting"
    assert world.records == [("stopped", "forever")]


def test_a_skill_that_ended_is_not_halted_when_its_tree_resets_it(write_tree, registry) -> None:
    """Stress soft_cover 1013: a drag that had ended stopped the arm when its sequence reset it, which let go of the
    squeeze on the target a later skill had lifted. A skill stops its motion only when halted while RUNNING; the
    sequence's end resets its finished children to INVALID without that."""
    text = (
        "tree: t\nroot:\n  sequence:\n    memory: true\n    children:\n"
        "      - wait_sim: {name: done first, seconds: 0.2}\n"
        "      - wait_sim: {name: then halted, seconds: 1000000.0}\n"
    )
    world = ClockWorld()
    result = run_tree(load_tree(write_tree(text), registry), world, limits=RunLimits(max_ticks=10))
    assert result.status == "LIMIT"
    assert world.records == [("stopped", "then halted")]
    world = ClockWorld()
    ended = run_tree(load_tree(write_tree(text.replace("1000000.0", "0.2")), registry), world)
    assert ended.status == "SUCCESS"
    assert world.records == [], "the sequence's reset of its ended children halts nothing"


def test_ctrl_c_stops_cleanly_with_status_interrupted(write_tree, registry) -> None:
    document = load_tree(write_tree("tree: t\nroot:\n  wait_sim: {name: forever, seconds: 1000000.0}\n"), registry)
    world = ClockWorld(interrupt_at_tick=3)
    result = run_tree(document, world)
    assert result.status == "INTERRUPTED"
    assert result.ticks == 3 and result.stopped_at is not None
    assert world.records == [("stopped", "forever")]


def test_a_built_tree_runs_again_from_its_initial_blackboard(write_tree, registry) -> None:
    text = """tree: t
parameters:
  tag: {type: str, default: a}
root:
  sequence:
    memory: true
    children:
      - selector:
          memory: true
          children:
            - condition: {key: "{estimate}"}
            - locate_tag: {tag: "{tag}", estimate: "{estimate}"}
      - record: {value: "{estimate}"}
"""
    built = build_tree(load_tree(write_tree(text), registry))
    first, second = ClockWorld(), ClockWorld()
    assert run_tree(built, first).status == "SUCCESS"
    assert run_tree(built, second, parameters={"tag": "b"}).status == "SUCCESS"
    assert first.records == [("value", "estimate-of-a")]
    assert second.records == [("value", "estimate-of-b")]


def test_a_path_is_loaded_and_a_bad_file_raises_before_anything_runs(data_dir, write_tree, registry) -> None:
    from rfgrasp_bt.errors import InputError

    world = ClockWorld()
    assert run_tree(data_dir / RETRIEVE, world, registry=registry).status == "SUCCESS"
    with pytest.raises(InputError):
        run_tree(write_tree("tree: t\nroot:\n  nope: {}\n"), world, registry=registry)


def test_results_serialise_to_json(data_dir, registry) -> None:
    result = run_tree(load_tree(data_dir / RETRIEVE, registry), ClockWorld(), parameters={"max_attempts": 1})
    data = json.loads(json.dumps(result.to_dict()))
    assert data["status"] == "FAILURE" and data["failure"]["path"].endswith("/flaky")


def test_make_world_says_when_the_simulation_is_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "rfgrasp_bt.sim", None)
    with pytest.raises(WorldUnavailable, match="the simulated world is missing"):
        make_world("scenario.yaml", seed=0)


class Boom(Skill):
    """Raise on the third tick (a bug in a skill)."""

    NAME = "boom"

    def initialise(self) -> None:
        self.count = 0

    def update(self) -> Status:
        self.count += 1
        if self.count == 3:
            raise RuntimeError("lost the gripper's serial port")
        return Status.RUNNING


def test_a_skill_that_raises_is_a_failure_with_its_reason_and_the_running_nodes_stop(write_tree, registry) -> None:
    registry.register(Boom)
    text = "tree: t\nroot:\n  parallel:\n    children:\n      - wait_sim: {name: w, seconds: 100.0}\n      - boom: {}\n"
    world = ClockWorld()
    result = run_tree(load_tree(write_tree(text), registry), world)
    assert result.status == "FAILURE" and result.ticks == 3
    assert result.failure is not None and result.failure.path.endswith("/boom")
    assert result.failure.message == "raised RuntimeError: lost the gripper's serial port"
    assert result.metrics["skill_exceptions"] == 1.0
    assert world.records == [("stopped", "w")]


def test_a_tree_recovers_from_a_skill_that_raises(write_tree, registry) -> None:
    registry.register(Boom)
    text = """tree: t
root:
  selector:
    memory: true
    children:
      - boom: {}
      - record: {value: recovered}
"""
    world = ClockWorld()
    result = run_tree(load_tree(write_tree(text), registry), world)
    assert result.status == "SUCCESS"
    assert world.records == [("value", "recovered")]
    assert result.metrics["skill_exceptions"] == 1.0

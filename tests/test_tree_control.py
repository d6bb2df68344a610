"""The BehaviorTree.CPP-style nodes: blackboard writes, always_*, sleep / delay / wall_timeout,
if_then_else, while_do_else, switch, parallel thresholds, entry-to-entry conditions, declared outputs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from test_tree_nodes import tree, values

import rfgrasp_bt.cli as cli
import rfgrasp_bt.runtime
from rfgrasp_bt.tree import validate_tree

EXAMPLES = Path(__file__).parent / "data" / "examples"


def seq(*children: str) -> str:
    body = "".join(f"    - {child}\n" for child in children)
    return f"sequence:\n  memory: true\n  children:\n{body}"


def test_set_blackboard_writes_literals_and_copies_entries(run_text) -> None:
    result, world = run_text(
        tree(
            seq(
                "set_blackboard: {key: '{a}', value: [1, 2]}",
                "set_blackboard: {key: '{b}', value: '{a}'}",
                "record: {value: '{b}'}",
            )
        )
    )
    assert result.status == "SUCCESS" and values(world) == [[1, 2]]


def test_set_blackboard_needs_a_key_to_write(write_tree, registry) -> None:
    problems = validate_tree(write_tree(tree("set_blackboard: {key: a, value: 1}")), registry)
    assert [p.message for p in problems] == ["'set_blackboard.key' is written: bind it to a {key}, got 'a'"]


@pytest.mark.parametrize(("node", "status"), [("always_success: {}", "SUCCESS"), ("always_failure: {}", "FAILURE")])
def test_always_leaves(run_text, node: str, status: str) -> None:
    assert run_text(tree(node))[0].status == status


def test_sleep_and_delay_wait_simulated_time(run_text) -> None:
    result, world = run_text(tree(seq("sleep: {seconds: 0.3}", "delay: {seconds: 0.5, child: {record: {value: x}}}")))
    assert result.status == "SUCCESS" and values(world) == ["x"]
    assert result.sim_time == pytest.approx(0.8)  # 0.1 s control period


def test_wall_timeout_fails_on_the_wall_clock(run_text) -> None:
    result, _ = run_text(tree("wall_timeout: {seconds: 0.05, child: {succeed_after: {ticks: 1000000}}}"))
    assert result.status in ("FAILURE", "LIMIT")
    passed, _ = run_text(tree("wall_timeout: {seconds: 60, child: {succeed_after: {ticks: 3}}}"))
    assert passed.status == "SUCCESS"


def test_if_then_else_picks_a_branch_once(run_text) -> None:
    text = tree(
        "if_then_else:\n  children:\n    - condition: {key: '{m}', equals: a}\n"
        "    - record: {value: then}\n    - record: {value: else}",
        "m: {type: str, default: a}",
    )
    assert values(run_text(text)[1]) == ["then"]
    assert values(run_text(text, {"m": "b"})[1]) == ["else"]
    no_else = tree("if_then_else:\n  children:\n    - always_failure: {}\n    - record: {value: then}")
    assert run_text(no_else)[0].status == "FAILURE"


def test_while_do_else_rechecks_and_halts_the_branch_it_leaves(run_text) -> None:
    # the condition holds for two ticks (the entry is written on the second), then the else branch runs
    text = tree(
        "parallel:\n  policy: success_on_one\n  children:\n"
        "    - sequence: {memory: true, children: [succeed_after: {ticks: 2},"
        " set_blackboard: {key: '{stop}', value: 1}]}\n"
        "    - while_do_else:\n        children:\n          - inverter: {child: {condition: {key: '{stop}'}}}\n"
        "          - succeed_after: {ticks: 100}\n          - record: {value: switched}\n"
    )
    result, world = run_text(text)
    assert result.status == "SUCCESS" and values(world) == ["switched"]


def test_switch_runs_the_matching_case_or_the_default(run_text) -> None:
    text = tree(
        "switch:\n  key: '{mode}'\n  cases: [a, 2]\n  children:\n"
        "    - record: {value: A}\n    - record: {value: two}\n    - record: {value: default}",
        "mode: {type: any, default: a}",
    )
    assert values(run_text(text)[1]) == ["A"]
    assert values(run_text(text, {"mode": "2"})[1]) == ["two"]  # compared as text too
    assert values(run_text(text, {"mode": "z"})[1]) == ["default"]


def test_switch_needs_one_child_per_case_and_a_default(write_tree, registry) -> None:
    text = tree("switch:\n  key: '{m}'\n  cases: [a, b]\n  children: [always_success: {}, always_success: {}]", "m: {}")
    problems = validate_tree(write_tree(text), registry)
    assert [p.message for p in problems] == ["'switch' takes one child per case plus a default child last, got 2"]


@pytest.mark.parametrize(
    ("thresholds", "status", "ticks"),
    [
        ("success_threshold: 2", "FAILURE", 1),  # failure_threshold defaults to 1
        ("success_threshold: 2, failure_threshold: 2", "SUCCESS", 3),
        ("success_threshold: -1, failure_threshold: 2", "FAILURE", 1),  # all three can no longer succeed
    ],
)
def test_parallel_thresholds(run_text, thresholds: str, status: str, ticks: int) -> None:
    settings = "".join(f"  {item}\n" for item in thresholds.split(", "))
    text = tree(
        f"parallel:\n{settings}  children: [succeed_after: {{ticks: 1}}, succeed_after: {{ticks: 3}}, fail_with: {{}}]"
    )
    result, _ = run_text(text)
    assert (result.status, result.ticks) == (status, ticks)


def test_parallel_thresholds_beyond_the_children_are_reported(write_tree, registry) -> None:
    text = tree("parallel:\n  success_threshold: 3\n  children: [always_success: {}, always_success: {}]")
    messages = [p.message for p in validate_tree(write_tree(text), registry)]
    assert messages == ["'parallel' takes at least as many children as its thresholds, got 2"]


def test_conditions_compare_with_another_entry(run_text) -> None:
    text = tree(
        seq("condition: {key: '{a}', less: '{b}'}", "record: {value: ok}"),
        "a: {type: int, default: 1}\nb: {type: int, default: 2}",
    )
    assert values(run_text(text)[1]) == ["ok"]
    assert run_text(text, {"a": 3})[0].status == "FAILURE"


def test_an_output_that_nothing_writes_is_reported(write_tree, registry) -> None:
    text = "tree: t\noutputs:\n  result: {type: str}\nroot: {always_success: {}}\n"
    problems = validate_tree(write_tree(text), registry)
    assert [p.message for p in problems] == ["output 'result' is declared but no node of the tree writes it"]


def test_a_subtree_output_must_be_bound_to_a_key(write_tree, registry) -> None:
    write_tree((EXAMPLES / "pick.yaml").read_text(), "pick.yaml")
    main = write_tree("tree: m\nroot:\n  subtree: {file: pick.yaml, with: {target: t, picked: here}}\n")
    messages = [p.message for p in validate_tree(main, registry)]
    assert messages == ["subtree output 'picked' is written: bind it to a {key}, got 'here'"]


def test_run_json_reports_the_final_outputs(monkeypatch: pytest.MonkeyPatch, use_fake_registry) -> None:
    from fakes import ClockWorld

    monkeypatch.setattr(rfgrasp_bt.runtime, "make_world", lambda scenario, seed, logger: ClockWorld())
    result = CliRunner().invoke(cli.main, ["run", str(EXAMPLES / "control.yaml"), "--scenario", "s.yaml", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["outputs"] == {"plan": "sort every item"}

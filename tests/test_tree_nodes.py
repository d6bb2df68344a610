"""Every composite, decorator and leaf node type, run on the fake world with the fake skills."""

from __future__ import annotations

import textwrap

import pytest

from rfgrasp_bt.runtime import RunLimits


def tree(root: str, parameters: str = "") -> str:
    """A tree file around a root node written at column 0."""
    body = textwrap.indent(textwrap.dedent(root).strip(), "  ")
    params = f"parameters:\n{textwrap.indent(textwrap.dedent(parameters).strip(), '  ')}\n" if parameters else ""
    return f"tree: t\n{params}root:\n{body}\n"


def values(world) -> list:
    return [value for _, value in world.records]


def test_sequence_with_memory_resumes_at_the_running_child(run_text) -> None:
    result, world = run_text(
        tree("""
        sequence:
          memory: true
          children:
            - record: {value: first}
            - succeed_after: {ticks: 3}
        """)
    )
    assert result.status == "SUCCESS" and result.ticks == 3
    assert values(world) == ["first"]


def test_sequence_without_memory_rechecks_earlier_children_every_tick(run_text) -> None:
    result, world = run_text(
        tree("""
        sequence:
          memory: false
          children:
            - record: {value: check}
            - succeed_after: {ticks: 3}
        """)
    )
    assert result.status == "SUCCESS"
    assert values(world) == ["check", "check", "check"]


def test_sequence_fails_at_the_first_failing_child(run_text) -> None:
    result, world = run_text(
        tree("""
        sequence:
          memory: true
          children:
            - fail_with: {message: no tag answered}
            - record: {value: never}
        """)
    )
    assert result.status == "FAILURE"
    assert result.failure is not None and result.failure.message == "no tag answered"
    assert world.records == []


@pytest.mark.parametrize("node", ["selector", "fallback"])
def test_selector_and_its_fallback_alias_stop_at_the_first_success(run_text, node: str) -> None:
    result, world = run_text(
        tree(f"""
        {node}:
          memory: true
          children:
            - fail_with: {{message: first option failed}}
            - record: {{value: second}}
            - record: {{value: third}}
        """)
    )
    assert result.status == "SUCCESS"
    assert values(world) == ["second"]


def test_selector_fails_when_every_child_fails_and_reports_the_last_one(run_text) -> None:
    result, _ = run_text(
        tree("""
        selector:
          memory: false
          children:
            - fail_with: {message: a}
            - fail_with: {name: last resort, message: b}
        """)
    )
    assert result.status == "FAILURE"
    assert result.failure is not None
    assert result.failure.path == "selector/last resort" and result.failure.message == "b"


def test_a_failed_fallback_reports_the_action_that_failed_not_a_guard_that_did_not_apply(run_text) -> None:
    """soft_cover's shape: the primary way fails, then the alternative's guard does not hold."""
    result, _ = run_text(
        tree(
            """
        fallback:
          memory: true
          children:
            - sequence:
                name: uncover
                memory: true
                children:
                  - fail_with: {name: remove cover, message: the cover slipped out of the jaws}
            - sequence:
                name: the target came up with the cover
                memory: true
                children:
                  - condition: {key: "{lifted_target}", equals: true}
                  - fail_with: {message: never runs}
        """,
            "lifted_target: {type: bool, default: false}",
        )
    )
    assert result.status == "FAILURE" and result.failure is not None
    assert result.failure.path == "fallback/uncover/remove cover"
    assert result.failure.message == "the cover slipped out of the jaws"


def test_parallel_success_on_all_waits_for_the_slowest_child(run_text) -> None:
    result, _ = run_text(
        tree("""
        parallel:
          children:
            - succeed_after: {ticks: 4}
            - succeed_after: {ticks: 1}
        """)
    )
    assert result.status == "SUCCESS" and result.ticks == 4


@pytest.mark.parametrize(("synchronise", "records"), [("true", 1), ("false", 3)])
def test_parallel_synchronise_skips_children_that_already_succeeded(run_text, synchronise: str, records: int) -> None:
    result, world = run_text(
        tree(f"""
        parallel:
          synchronise: {synchronise}
          children:
            - record: {{value: done}}
            - succeed_after: {{ticks: 3}}
        """)
    )
    assert result.status == "SUCCESS" and result.ticks == 3
    assert len(world.records) == records


def test_parallel_success_on_one_ends_with_the_fastest_child(run_text) -> None:
    result, _ = run_text(
        tree("""
        parallel:
          policy: success_on_one
          children:
            - succeed_after: {ticks: 9}
            - succeed_after: {ticks: 2}
        """)
    )
    assert result.status == "SUCCESS" and result.ticks == 2


@pytest.mark.parametrize(("attempts", "status", "runs"), [(3, "SUCCESS", 3), (2, "FAILURE", 2)])
def test_retry_counts_attempts_in_total(run_text, attempts: int, status: str, runs: int) -> None:
    result, _ = run_text(
        tree(
            """
        retry:
          attempts: "{n}"
          child:
            flaky: {failures: 2}
        """,
            "n: {type: int, default: 1}",
        ),
        parameters={"n": attempts},
    )
    assert result.status == status
    assert result.metrics["flaky_runs"] == runs


def test_repeat_runs_its_child_count_times(run_text) -> None:
    result, world = run_text(tree("repeat: {count: 3, child: {record: {value: x}}}"))
    assert result.status == "SUCCESS"
    assert values(world) == ["x", "x", "x"]


def test_timeout_fails_on_simulated_time_and_stops_the_child(run_text) -> None:
    result, _ = run_text(tree("timeout: {seconds: 0.35, child: {wait_sim: {seconds: 10}}}"))
    assert result.status == "FAILURE"
    assert result.failure is not None and "timed out after 0.35 s of simulated time" in result.failure.message
    assert result.sim_time == pytest.approx(0.4)


def test_timeout_passes_a_child_that_finishes_in_time(run_text) -> None:
    result, _ = run_text(tree("timeout: {seconds: 1.0, child: {wait_sim: {seconds: 0.2}}}"))
    assert result.status == "SUCCESS"
    assert result.sim_time == pytest.approx(0.2)


@pytest.mark.parametrize(
    ("decorator", "child", "status"),
    [
        ("inverter", "fail_with: {}", "SUCCESS"),
        ("inverter", "record: {value: 1}", "FAILURE"),
        ("failure_is_success", "fail_with: {}", "SUCCESS"),
        ("success_is_failure", "record: {value: 1}", "FAILURE"),
        ("running_is_success", "succeed_after: {ticks: 50}", "SUCCESS"),
        ("running_is_failure", "succeed_after: {ticks: 50}", "FAILURE"),
        ("failure_is_running", "fail_with: {}", "LIMIT"),
        ("success_is_running", "record: {value: 1}", "LIMIT"),
        ("pass_through", "fail_with: {}", "FAILURE"),
    ],
)
def test_status_decorators_map_the_childs_status(run_text, decorator: str, child: str, status: str) -> None:
    result, _ = run_text(tree(f"{decorator}:\n  child:\n    {child}"), limits=RunLimits(max_ticks=5))
    assert result.status == status
    if status != "LIMIT":
        assert result.ticks == 1


def test_until_success_reruns_a_failing_child(run_text) -> None:
    result, _ = run_text(tree("until_success: {child: {flaky: {failures: 3}}}"))
    assert result.status == "SUCCESS"
    assert result.metrics["flaky_runs"] == 4


def test_until_failure_reruns_a_succeeding_child(run_text) -> None:
    result, _ = run_text(tree("until_failure: {child: {inverter: {child: {flaky: {failures: 2}}}}}"))
    assert result.status == "FAILURE"
    assert result.metrics["flaky_runs"] == 3


def test_one_shot_runs_its_child_once_then_replays_the_result(run_text) -> None:
    result, world = run_text(tree("repeat: {count: 3, child: {one_shot: {child: {record: {value: once}}}}}"))
    assert result.status == "SUCCESS"
    assert values(world) == ["once"]


def test_one_shot_on_success_retries_until_one_success(run_text) -> None:
    result, _ = run_text(
        tree(
            "repeat: {count: 2, child: {retry: {attempts: 5, child: "
            "{one_shot: {policy: on_success, child: {flaky: {failures: 2}}}}}}}"
        )
    )
    assert result.status == "SUCCESS"
    assert result.metrics["flaky_runs"] == 3


@pytest.mark.parametrize(
    ("check", "status"),
    [
        ("equals: 3", "SUCCESS"),
        ("not_equals: 3", "FAILURE"),
        ("greater: 2", "SUCCESS"),
        ("greater_equal: 4", "FAILURE"),
        ("less: 3.5", "SUCCESS"),
        ("less_equal: 2", "FAILURE"),
        ("exists: true", "SUCCESS"),
    ],
)
def test_condition_compares_a_blackboard_entry(run_text, check: str, status: str) -> None:
    result, _ = run_text(tree(f'condition: {{key: "{{n}}", {check}}}', "n: {type: int, default: 3}"))
    assert result.status == status


def test_condition_fails_while_the_entry_is_not_written_yet(run_text) -> None:
    result, world = run_text(
        tree("""
        sequence:
          memory: true
          children:
            - selector:
                memory: false
                children:
                  - condition: {key: "{estimate}"}
                  - locate_tag: {tag: a, estimate: "{estimate}"}
            - condition: {key: "{estimate}", equals: estimate-of-a}
            - record: {value: "{estimate}"}
        """)
    )
    assert result.status == "SUCCESS"
    assert values(world) == ["estimate-of-a"]


def test_for_each_runs_the_child_once_per_item_with_the_item_bound(run_text) -> None:
    result, world = run_text(
        tree("""
        sequence:
          memory: true
          children:
            - list_targets: {count: 3, targets: "{targets}"}
            - for_each:
                items: "{targets}"
                as: target
                child:
                  sequence:
                    memory: true
                    children:
                      - succeed_after: {ticks: 2}
                      - record: {value: "{target}"}
        """)
    )
    assert result.status == "SUCCESS"
    assert values(world) == ["t0", "t1", "t2"]


def test_for_each_over_a_literal_list_and_over_an_empty_one(run_text) -> None:
    result, world = run_text(tree("for_each: {items: [a, b], as: x, child: {record: {value: '{x}'}}}"))
    assert result.status == "SUCCESS" and values(world) == ["a", "b"]
    result, world = run_text(tree("for_each: {items: [], as: x, child: {record: {value: '{x}'}}}"))
    assert result.status == "SUCCESS" and world.records == []


def test_for_each_fails_when_the_child_fails_for_an_item(run_text) -> None:
    result, world = run_text(
        tree("""
        for_each:
          items: [1, 2, 3]
          as: i
          child:
            sequence:
              memory: true
              children:
                - record: {value: "{i}"}
                - condition: {key: "{i}", less: 2}
        """)
    )
    assert result.status == "FAILURE"
    assert values(world) == [1, 2]


def test_literals_are_coerced_to_the_declared_port_types(run_text) -> None:
    result, world = run_text(tree("typed: {speed: 2, point: [0.1, 0, 0.3], names: [a, b], mode: slow}"))
    assert result.status == "SUCCESS"
    seen = world.records[0][1]
    assert isinstance(seen["speed"], float) and seen["speed"] == 2.0
    assert seen["point"].tolist() == [0.1, 0.0, 0.3]
    assert seen["names"] == ["a", "b"] and seen["mode"] == "slow"

"""Suite files: built-in suites expand to the paper's grid, malformed ones are refused at path:line:col."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from click.testing import CliRunner

from rfgrasp_bt.errors import InputError
from rfgrasp_bt.eval.cli import bench
from rfgrasp_bt.eval.paper import PAPER_SCENARIOS
from rfgrasp_bt.eval.spec import TrialSpec
from rfgrasp_bt.eval.suite import builtin_suites, load_suite, parse_filters

GOOD = """\
suite: mini
seeds: [3, 5]
systems:
  baseline: {kind: synthetic}
  rfgrasp: {label: RF-Grasp, kind: synthetic, parameters: {grasp_success: 0.9}}
scenarios:
  - {name: M1N1, generate: {occlusions: 1, distractors: 1}}
  - name: only_ours
    generate: {occlusions: 2, distractors: 0, target_occlusion: full}
    systems: [rfgrasp]
    parameters: {delay: 0.0}
    limits: {exploration_budget: 7.5}
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "suite.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def problems(path: Path) -> list[str]:
    with pytest.raises(InputError) as info:
        load_suite(path)
    return [str(p) for p in info.value.problems]


def test_a_suite_expands_seed_major_with_shared_scenarios(tmp_path: Path) -> None:
    suite = load_suite(write(tmp_path, GOOD))
    specs = suite.trials()
    assert [(s.seed, s.scenario_name, s.system) for s in specs] == [
        (3, "M1N1", "baseline"),
        (3, "M1N1", "rfgrasp"),
        (3, "only_ours", "rfgrasp"),
        (5, "M1N1", "baseline"),
        (5, "M1N1", "rfgrasp"),
        (5, "only_ours", "rfgrasp"),
    ]
    assert specs[0].label == "baseline" and specs[1].label == "RF-Grasp"
    assert specs[2].parameters == {"grasp_success": 0.9, "delay": 0.0}
    assert specs[2].scenario == {
        "generate": {"occlusions": 2, "distractors": 0, "target_occlusion": "full", "start": "fixed"}
    }
    assert specs[0].scenario["generate"]["start"] == "hidden"
    assert specs[0].scenario["generate"]["target_occlusion"] == "partial"
    assert specs[0].limits == {"max_grasp_attempts": 10, "exploration_budget": 5.0}
    assert specs[2].limits == {"max_grasp_attempts": 10, "exploration_budget": 7.5}
    assert len({s.trial_id for s in specs}) == len(specs)
    # Same scenario and seed for both systems: only the system differs.
    assert specs[0].scenario == specs[1].scenario and specs[0].seed == specs[1].seed

    assert [s.seed for s in suite.trials(seeds=1)] == [0, 0, 0]
    only = suite.trials(filters=parse_filters(["system=rf*", "seed=5"]))
    assert [(s.seed, s.scenario_name) for s in only] == [(5, "M1N1"), (5, "only_ours")]
    assert len(suite.trials(filters=parse_filters(["*/M1N1/*"]))) == 4
    with pytest.raises(ValueError, match="bad filter"):
        parse_filters(["colour=green"])


def test_a_changed_parameter_changes_the_trial_id(tmp_path: Path) -> None:
    before = load_suite(write(tmp_path, GOOD)).trials()[1].trial_id
    after = load_suite(write(tmp_path, GOOD.replace("0.9", "0.8"))).trials()[1].trial_id
    assert before.split("-")[0] == after.split("-")[0] == "rfgrasp/M1N1/3"
    assert before != after


def test_builtin_paper_suite_is_the_papers_grid() -> None:
    assert {"paper", "generalized"} <= set(builtin_suites())
    suite = load_suite("paper")
    specs = suite.trials()
    assert len(specs) == 2 * 6 * 10
    assert [s.occlusions_distractors for s in specs[:12:2]] == list(PAPER_SCENARIOS)
    assert {s.scenario["generate"]["target_occlusion"] for s in specs} == {"partial"}
    assert {s.system for s in specs} == {"baseline", "rfgrasp"}


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "suite: x\nseeds: 2\nsystems: {a: {kind: synthetic}}\nscenarios:\n"
            "  - {name: s, generate: {occlusions: 1}}\n",
            ["suite.yaml:5:25: 'generate' needs 'distractors'"],
        ),
        (
            "suite: x\nseeds: 0\nsystems: {a: {kind: synthetic}}\nscenarios: [{name: s, file: nowhere.yaml}]\n",
            ["suite.yaml:2:8: 'seeds' must be a positive integer", "suite.yaml:4:29: file not found: nowhere.yaml"],
        ),
        (
            "suite: x\nseeds: 1\nsystems:\n  a: {kind: magic, colour: red}\nscenarios:\n"
            "  - {name: s, generate: {occlusions: 1, distractors: 2}, systems: [a, b]}\n",
            [
                "suite.yaml:4:13: unknown trial kind 'magic'",
                "suite.yaml:4:20: system 'a' has no 'colour' (valid: kind, label, parameters, success, tree)",
                "suite.yaml:6:71: unknown system 'b'",
            ],
        ),
        (
            "suite: x\nseeds: 1\nsystems: {a: {tree: missing/tree.yaml}}\nscenarios:\n"
            "  - {name: s, generate: {occlusions: -1, distractors: 2, target_occlusion: half}}\n"
            "  - {name: s, file: x.yaml, generate: {occlusions: 1, distractors: 1}}\n",
            [
                "suite.yaml:3:21: file not found: missing/tree.yaml",
                "suite.yaml:5:38: 'occlusions' must be",
                "suite.yaml:5:76: 'target_occlusion' must be 'partial' or 'full'",
                "suite.yaml:6:5: a scenario needs exactly one",
                "suite.yaml:6:12: scenario name 's' is used twice",
            ],
        ),
        (
            "suite: x\nseeds: 1\nsystems: {a: {kind: synthetic}}\nscenarios:\n  - {name: s, generate: {occlusions: 1\n",
            ["suite.yaml:6:1: YAML syntax"],
        ),
        ("- just\n- a list\n", ["suite.yaml:1:1: a suite file must be a mapping"]),
    ],
)
def test_malformed_suites_are_refused_with_positions(tmp_path: Path, text: str, expected: list[str]) -> None:
    found = problems(write(tmp_path, text))
    assert len(found) == len(expected), found
    for got, want in zip(found, expected, strict=True):
        assert got.startswith(str(tmp_path / want.split(":", 1)[0]) + ":" + want.split(":", 1)[1]), (got, want)


def test_cli_refuses_a_malformed_suite_with_exit_2(tmp_path: Path) -> None:
    path = write(tmp_path, "suite: x\nseeds: 1\nsystems: {a: {kind: synthetic}}\nscenarios: 3\n")
    result = CliRunner().invoke(bench, [str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert f"{path}:4:12: 'scenarios' must be a non-empty list" in result.output
    assert not (tmp_path / "out").exists()

    unknown = CliRunner().invoke(bench, ["no-such-suite"])
    assert unknown.exit_code == 2
    assert "no-such-suite:1:1: no such suite file or built-in suite (built-in: generalized, paper" in unknown.output


def test_real_time_trials_get_their_own_ids_and_lock_step_ids_do_not_change(tmp_path: Path) -> None:
    spec = load_suite(write(tmp_path, GOOD)).trials()[1]
    assert "realtime" not in spec.to_dict()  # the ids of stored lock-step results stay what they were
    realtime = replace(spec, realtime=True)
    assert realtime.to_dict()["realtime"] is True and realtime.trial_id != spec.trial_id
    assert TrialSpec.from_dict(realtime.to_dict()) == realtime and TrialSpec.from_dict(spec.to_dict()) == spec

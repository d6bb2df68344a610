"""The rfgrasp CLI in-process (click's CliRunner): output, --json, and exit codes 0 / 1 / 2 / 130."""

from __future__ import annotations

import io
import json
from pathlib import Path

import py_trees
import pytest
import rerun as rr
from click.testing import CliRunner
from fakes import ClockWorld

import rfgrasp_bt.cli as cli
import rfgrasp_bt.runtime
from rfgrasp_bt.runtime import WorldUnavailable
from rfgrasp_bt.viz.logger import DEFAULT_VIEWER_URL
from rfgrasp_bt.viz.trace import StatusTrace

EXAMPLES = Path(__file__).parent / "data" / "examples"
RETRIEVE = str(EXAMPLES / "retrieve.yaml")


@pytest.fixture
def worlds(monkeypatch: pytest.MonkeyPatch, use_fake_registry) -> list[tuple[Path, int, ClockWorld]]:
    """Every world `rfgrasp run` makes, as (scenario, seed, world)."""
    made: list[tuple[Path, int, ClockWorld]] = []

    def make_world(scenario, seed, logger):
        world = ClockWorld()
        made.append((Path(scenario), seed, world))
        return world

    monkeypatch.setattr(rfgrasp_bt.runtime, "make_world", make_world)
    return made


def invoke(*args: str):
    return CliRunner().invoke(cli.main, list(args), catch_exceptions=False)


def test_run_prints_a_summary_and_exits_0_on_success(worlds, tmp_path: Path) -> None:
    result = invoke("run", RETRIEVE, "--scenario", str(tmp_path / "s.yaml"), "--seed", "4")
    assert result.exit_code == 0, result.output
    assert "retrieve: SUCCESS" in result.output and "flaky_runs: 3" in result.output
    ((scenario, seed, world),) = worlds
    assert scenario == tmp_path / "s.yaml" and seed == 4 and world.closed


def test_run_json_is_one_object_and_failure_exits_1(worlds) -> None:
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml", "--set", "max_attempts=2", "--json")
    assert result.exit_code == 1
    data = json.loads(result.output)
    assert data["status"] == "FAILURE" and data["parameters"]["max_attempts"] == 2
    assert data["failure"] == {
        "path": "retrieve target/retry/attempt/flaky",
        "type": "Flaky",
        "message": "run 2 failed",
    }
    assert data["seed"] == 0 and data["scenario"] == "s.yaml"


def test_run_limit_exits_1(worlds) -> None:
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml", "--max-ticks", "1")
    assert result.exit_code == 1
    assert "retrieve: LIMIT (max_ticks 1 reached)" in result.output
    assert "stopped at: retrieve target/retry/attempt/succeed_after" in result.output


def test_run_uses_the_trees_default_scenario_found_above_the_tree(worlds, tmp_path: Path) -> None:
    (tmp_path / "trees").mkdir()
    (tmp_path / "sim" / "scenarios").mkdir(parents=True)
    (tmp_path / "sim" / "scenarios" / "one.yaml").write_text("{}\n")
    tree = tmp_path / "trees" / "t.yaml"
    tree.write_text("tree: t\nscenario: sim/scenarios/one.yaml\nroot:\n  record: {value: 1}\n")
    assert invoke("run", str(tree)).exit_code == 0
    assert worlds[0][0].resolve() == (tmp_path / "sim" / "scenarios" / "one.yaml").resolve()


def test_run_without_any_scenario_is_bad_input(worlds) -> None:
    result = invoke("run", RETRIEVE)
    assert result.exit_code == 2
    assert "the tree names no default 'scenario:': give --scenario FILE" in result.output
    assert worlds == []


def test_run_writes_a_rerun_recording(worlds, tmp_path: Path) -> None:
    out = tmp_path / "runs" / "demo.rrd"
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml", "--rerun", str(out))
    assert result.exit_code == 0 and f"recording: {out}" in result.output
    assert out.stat().st_size > 0


def test_ctrl_c_exits_130_and_still_closes_the_world(monkeypatch: pytest.MonkeyPatch, use_fake_registry) -> None:
    world = ClockWorld(interrupt_at_tick=1)
    monkeypatch.setattr(rfgrasp_bt.runtime, "make_world", lambda scenario, seed, logger: world)
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml")
    assert result.exit_code == 130 and "retrieve: INTERRUPTED" in result.output
    assert world.closed


def test_a_missing_world_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, use_fake_registry) -> None:
    def make_world(scenario, seed, logger):
        raise WorldUnavailable("the simulated world is missing: ...")

    monkeypatch.setattr(rfgrasp_bt.runtime, "make_world", make_world)
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml")
    assert result.exit_code == 1 and "Error: the simulated world is missing" in result.output


def test_an_unexpected_error_is_one_line_and_exit_1_and_debug_shows_the_traceback(
    monkeypatch: pytest.MonkeyPatch, use_fake_registry
) -> None:
    def make_world(scenario, seed, logger):
        raise ValueError("zero-size array to reduction operation minimum which has no identity")

    monkeypatch.setattr(rfgrasp_bt.runtime, "make_world", make_world)
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml")
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == [
        "retrieve: ERROR: ValueError: zero-size array to reduction operation minimum which has no identity"
        " (--debug shows the traceback)"
    ]
    debug = CliRunner().invoke(cli.main, ["run", RETRIEVE, "--scenario", "s.yaml", "--debug"])
    assert isinstance(debug.exception, ValueError)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "max_attempts=many"], "parameter 'max_attempts' = 'many': invalid literal for int()"),
        (["--set", "colour=red"], "unknown parameter 'colour'"),
        (["--set", "oops"], "--set:1:1: expected key=value, got 'oops'"),
    ],
)
def test_bad_set_values_exit_2_without_a_traceback(worlds, args: list[str], message: str) -> None:
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml", *args)
    assert result.exit_code == 2 and message in result.output
    assert "Traceback" not in result.output and worlds == []


def test_bad_trees_exit_2_listing_every_problem(worlds, tmp_path: Path) -> None:
    tree = tmp_path / "bad.yaml"
    tree.write_text(
        "tree: bad\nroot:\n  sequence:\n    memory: true\n    children:\n      - nope: {}\n      - record: {}\n"
    )
    result = invoke("run", str(tree), "--scenario", "s.yaml")
    assert result.exit_code == 2
    assert result.output.splitlines() == [
        f"{tree}:6:9: unknown node type 'nope'",
        f"{tree}:7:9: skill 'record' needs port 'value' (any: what to record)",
    ]
    missing = invoke("run", str(tmp_path / "missing.yaml"), "--scenario", "s.yaml")
    assert missing.exit_code == 2 and "missing.yaml:1:1: cannot read file" in missing.output


def test_usage_errors_exit_2(use_fake_registry) -> None:
    assert invoke("run", RETRIEVE, "--max-ticks", "0").exit_code == 2
    assert invoke("frobnicate").exit_code == 2


def test_validate_reports_each_file(use_fake_registry, tmp_path: Path) -> None:
    good = invoke("validate", *(str(p) for p in sorted(EXAMPLES.glob("*.yaml"))))
    assert good.exit_code == 0 and good.output.count(": ok") == len(list(EXAMPLES.glob("*.yaml")))
    bad = tmp_path / "bad.yaml"
    bad.write_text("tree: bad\nroot:\n  nope: {}\n")
    result = invoke("validate", RETRIEVE, str(bad), "--json")
    assert result.exit_code == 2
    data = json.loads(result.output)
    assert data["ok"] is False and data["files"][RETRIEVE] == []
    assert data["files"][str(bad)] == [{"path": str(bad), "line": 3, "col": 3, "message": "unknown node type 'nope'"}]


def test_show_prints_parameters_and_nodes(use_fake_registry) -> None:
    result = invoke("show", str(EXAMPLES / "sort_all.yaml"), "--set", "count=5")
    assert result.exit_code == 0
    lines = result.output.splitlines()
    assert "  count: int = 5  # how many targets to list" in lines
    assert "  sequence [memory]" in lines
    assert '  │   └── subtree "pick" (pick.yaml) with target={target}, picked={last_picked}, attempts=3' in lines
    assert any(line.endswith("locate_tag tag={target} estimate={estimate}") for line in lines)


def test_show_marks_required_parameters(use_fake_registry) -> None:
    result = invoke("show", str(EXAMPLES / "pick.yaml"))
    assert result.exit_code == 0
    assert "  target: str (required)  # EPC of the tag to pick" in result.output.splitlines()


def test_skills_lists_ports_and_docs(use_fake_registry) -> None:
    result = invoke("skills")
    assert result.exit_code == 0
    assert "locate_tag  (fake_skills.LocateTag)" in result.output
    assert "  estimate: str [output]  where the tag is" in result.output
    data = json.loads(invoke("skills", "--json").output)
    assert data["flaky"]["ports"]["failures"]["required"] is True
    assert data["flaky"]["condition"] is False


def test_skills_marks_the_checks() -> None:
    listing = invoke("skills").output.splitlines()
    assert "tag_in_gripper  (rfgrasp_bt.skills.rfid.TagInGripper)  [check]" in listing
    assert "attempt_grasp  (rfgrasp_bt.skills.grasping.AttemptGrasp)" in listing


def test_schema_accepts_the_examples_and_rejects_bad_trees(use_fake_registry) -> None:
    import jsonschema  # a dev dependency
    import yaml

    schema = json.loads(invoke("schema").output)
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    for path in EXAMPLES.glob("*.yaml"):
        errors = list(validator.iter_errors(yaml.safe_load(path.read_text())))
        assert errors == [], (path, errors[:1])
    bad = {"tree": "t", "root": {"locate_tag": {"tag": 3, "estimate": "{e}"}}}
    assert list(validator.iter_errors(bad))
    assert list(validator.iter_errors({"tree": "t", "root": {"sequence": {"children": [{"fail_with": None}]}}}))


def test_a_broken_lazy_command_only_breaks_itself(monkeypatch: pytest.MonkeyPatch, use_fake_registry) -> None:
    monkeypatch.setitem(cli.LAZY_COMMANDS, "broken", "no_such_module_here:command")
    listing = invoke("--help")
    assert listing.exit_code == 0 and "broken" in listing.output and "validate" in listing.output
    result = invoke("broken", "--anything")
    assert result.exit_code == 1
    assert "'rfgrasp broken' is unavailable: no_such_module_here:command cannot be loaded" in result.output
    assert invoke("validate", RETRIEVE).exit_code == 0


def test_trace_prints_the_tree_with_statuses_whenever_a_status_changes(worlds) -> None:
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml", "--trace")
    assert result.exit_code == 0, result.output
    snapshots = result.output.split("--- tick ")[1:]
    ticks = int(result.output.split("  ticks ")[1].split(",")[0])
    assert 2 <= len(snapshots) <= ticks
    assert snapshots[0].startswith("1\n") and snapshots[-1].startswith(f"{ticks}\n")
    assert "[✓]" in snapshots[-1].splitlines()[1], "the root's final status: SUCCESS"


def test_the_trace_prints_only_when_a_status_changed() -> None:
    stream = io.StringIO()
    trace = StatusTrace(stream)
    root = py_trees.composites.Sequence("root", memory=True, children=[py_trees.behaviours.Running("wait")])
    for tick in (1, 2, 3):
        root.tick_once()
        trace(root, tick)
    assert stream.getvalue().count("--- tick ") == 1


@pytest.mark.parametrize("target", ["http://127.0.0.1:9876", "grpc://127.0.0.1:9876/proxy"])
def test_a_viewer_url_of_another_scheme_is_bad_input(worlds, target: str) -> None:
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml", "--rerun", target)
    assert result.exit_code == 2
    assert "rerun+http://HOST:PORT/proxy" in result.output and "connect" in result.output
    assert "Traceback" not in result.output


def test_rerun_connect_streams_to_a_running_viewer(worlds, monkeypatch: pytest.MonkeyPatch) -> None:
    urls: list[str | None] = []
    monkeypatch.setattr(rr.RecordingStream, "connect_grpc", lambda self, url=None, **_: urls.append(url))
    assert invoke("run", RETRIEVE, "--scenario", "s.yaml", "--rerun", "connect").exit_code == 0
    url = "rerun+http://10.0.0.5:9000/proxy"
    result = invoke("run", RETRIEVE, "--scenario", "s.yaml", "--rerun", url)
    assert result.exit_code == 0 and "recording:" not in result.output
    assert urls == [DEFAULT_VIEWER_URL, url]

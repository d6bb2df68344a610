"""The rerun view of a run: a recording rerun verifies, holding the tree graph, statuses and logs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import py_trees
import pytest
from fakes import ClockWorld

from rfgrasp_bt.runtime import run_tree
from rfgrasp_bt.tree import load_tree
from rfgrasp_bt.viz.blueprint import default_blueprint
from rfgrasp_bt.viz.logger import RerunLogger

RERUN = Path(sys.executable).with_name("rerun")


def rrd(*args: str) -> str:
    done = subprocess.run([str(RERUN), "rrd", *args], capture_output=True, text=True, timeout=120, check=True)
    return done.stdout + done.stderr


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from fake_skills import fake_registry

    py_trees.blackboard.Blackboard.clear()
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    logger = RerunLogger.to_file(path, default_blueprint())
    document = load_tree(Path(__file__).parent / "data" / "examples" / "sort_all.yaml", fake_registry())
    result = run_tree(document, ClockWorld(), logger=logger)
    logger.close()
    assert result.status == "SUCCESS"
    return path


def test_rerun_verifies_the_recording(recording: Path) -> None:
    assert "verified without error" in rrd("verify", str(recording))


def test_the_recording_holds_the_graph_statuses_and_logs(recording: Path) -> None:
    listing = rrd("print", "-v", str(recording))
    for column in (
        "/tree/graph/nodes@GraphNodes:positions",
        "/tree/graph/nodes@GraphNodes:colors",
        "/tree/graph/nodes@GraphEdges:edges",
        "/tree/graph/labels@GraphNodes:labels",
        "/tree/status/00_sequence@StateConfiguration:colors",
        "/tree/status/00_sequence@StateChange:state",
        "/tree/status/05_locate_tag@StateChange:state",
        "/tree/feedback@TextLog:text",
        "/tree/blackboard@TextLog:text",
        "/tree/text@TextDocument:text",
    ):
        assert column in listing, column


def test_blackboard_writes_and_statuses_are_on_the_tick_timeline(recording: Path) -> None:
    table = rrd("print", "-vvv", str(recording))
    assert "/pick/estimate = 'estimate-of-t1'  (locate_tag)" in table
    assert "/target = 't1'  (for_each)" in table
    assert "index_name: tick" in table and "index_name: sim_time" in table
    assert "[SUCCESS]" in table and "[RUNNING]" in table


def test_the_view_turns_the_activity_stream_off_again(data_dir, registry) -> None:
    logger, _sink = RerunLogger.in_memory()
    run_tree(load_tree(data_dir / "examples" / "retrieve.yaml", registry), ClockWorld(), logger=logger)
    logger.close()
    assert py_trees.blackboard.Blackboard.activity_stream is None

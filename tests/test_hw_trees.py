"""The four task trees, unchanged, on the hardware adapters over their fakes, through ``rfgrasp run --world``.

The fake cell (``hw_fakes.fake_cell_world``) is the simulator seen only through the adapters: ur-rtde's
interfaces, the dashboard and Robotiq sockets on loopback, a software RealSense, an LLRP reader on
loopback with phases synthesised from the simulated tags. It steps in lock-step, so runs repeat.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner
from hw_fakes import fake_cell_world

from rfgrasp_bt import worlds
from rfgrasp_bt.cli import main
from rfgrasp_bt.sim import load_world


def _fake_cell(request: worlds.WorldRequest):
    sim = load_world(request.scenario, seed=request.seed, logger=request.logger)
    return fake_cell_world(sim, request.seed, logger=request.logger)


@pytest.mark.slow
@pytest.mark.parametrize("tree", ["single_target", "soft_cover", "multi_pile", "prioritized_sorting"])
def test_the_task_trees_run_unchanged_on_the_hardware_adapters(monkeypatch, tree):
    plugin = worlds.WorldPlugin(_fake_cell, "the adapters over fakes", needs_scenario=True)
    monkeypatch.setitem(worlds._BUILTIN, "fake-cell", plugin)
    result = CliRunner().invoke(main, ["run", tree, "--world", "fake-cell", "--seed", "0", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output.strip().splitlines()[-1])
    assert report["status"] == "SUCCESS" and report["world"] == "fake-cell"
    assert report["metrics"].get("skill_exceptions", 0) == 0

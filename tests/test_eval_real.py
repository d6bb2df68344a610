"""One tiny real suite: the task trees in the simulated world, through the harness, on two backends."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from rfgrasp_bt import bundled
from rfgrasp_bt.eval import LocalExecutor, ResultStore, load_suite, run_suite, run_trial

REAL_SUITE = """\
suite: real-tiny
seeds: [0]
run_limits: {{max_sim_time: 400}}
systems:
  rfgrasp: {{label: RF-Grasp, tree: single_target}}
  baseline: {{label: Baseline, tree: baseline_single_target}}
scenarios:
  - {{name: M1N1, generate: {{occlusions: 1, distractors: 1, target_occlusion: partial}}}}
"""


def _missing() -> str | None:
    for tree in ("trees/single_target.yaml", "trees/baseline_single_target.yaml"):
        if bundled.find(tree, "tree") is None:
            return tree
    if importlib.util.find_spec("rfgrasp_bt.sim.scenarios") is None:
        return "rfgrasp_bt.sim.scenarios"
    from rfgrasp_bt.sim import scenarios

    return None if hasattr(scenarios, "generate") else "rfgrasp_bt.sim.scenarios.generate"


def _rrd_store_kinds(path: Path) -> str:
    """What ``rerun rrd print`` says of the stores in ``path`` (a Recording, and a Blueprint when one was sent)."""
    rerun = Path(sys.executable).with_name("rerun")
    done = subprocess.run([str(rerun), "rrd", "print", str(path)], capture_output=True, text=True, timeout=120)
    return done.stdout + done.stderr


pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(_missing() is not None, reason=f"needs {_missing()}"),
]


def test_a_tiny_real_suite_runs_and_is_judged_from_ground_truth(tmp_path: Path) -> None:
    import torch

    torch.set_num_threads(1)
    suite_path = tmp_path / "real.yaml"
    suite_path.write_text(REAL_SUITE.format(), encoding="utf-8")
    suite = load_suite(suite_path)
    outcome = run_suite(suite, tmp_path / "out", LocalExecutor(2), progress=False, record=True)
    assert outcome.ran == 2

    stored = {r.spec["system"]: r for r in ResultStore(outcome.results_path).results().values()}
    for system, result in stored.items():
        assert result.status != "ERROR", f"{system}: {result.failure}"
        # Exploration is part of the whole path (sampled per tick, so never longer).
        assert 0.0 <= result.exploration_distance <= result.travelled_distance + 1e-9
        held_nothing = sum(n for why, n in result.grasp_failures.items() if why != "refused")
        assert held_nothing == result.grasp_attempts - result.grasp_successes, "every failed grasp says why"
        if result.completed:
            assert result.status == "SUCCESS" and result.grasp_successes >= 1
            assert 1 <= result.grasp_attempts <= 10
        else:
            assert result.failure
        recording = tmp_path / "out" / result.recording
        assert recording.stat().st_size > 0
        assert "Blueprint" in _rrd_store_kinds(recording), "a bench recording opens in the same layout as a run's"
    summary = outcome.summary_path.read_text()
    assert "| RF-Grasp |" in summary and "| Baseline |" in summary

    # The same spec in this process gives the same result as in the worker process.
    spec = suite.trials()[0]
    again = run_trial(spec)
    first = next(r for r in stored.values() if r.trial_id == spec.trial_id)
    assert {k: v for k, v in again.outcome().items() if k != "recording"} == {
        k: v for k, v in first.outcome().items() if k != "recording"
    }


def test_a_trial_runs_in_real_time_and_records_its_tick_latency(tmp_path: Path) -> None:
    """rfgrasp bench --realtime: the tree ticks on the wall clock, so compute costs simulated time."""
    import torch

    torch.set_num_threads(1)
    suite_path = tmp_path / "real.yaml"
    suite_path.write_text(REAL_SUITE.format(), encoding="utf-8")
    suite = load_suite(suite_path)
    filters = [("system", "rfgrasp")]
    outcome = run_suite(suite, tmp_path / "out", LocalExecutor(1), filters=filters, progress=False, realtime=True)
    (result,) = ResultStore(outcome.results_path).results().values()
    assert result.spec["realtime"] is True and result.status in ("SUCCESS", "FAILURE"), result.failure
    assert result.tick_latency_p99 is not None and 0.0 < result.tick_latency_p99 <= result.tick_latency_max
    assert "## Real-time ticks" in outcome.summary_path.read_text()


def test_the_contact_trace_reruns_a_recorded_trial_and_meets_its_contacts(tmp_path: Path) -> None:
    """scripts/trace_contacts.py: the rerun of a bench trial from its results.jsonl spec counts what the bench did."""
    import re

    suite_path = tmp_path / "real.yaml"
    suite_path.write_text(REAL_SUITE.format(), encoding="utf-8")
    outcome = run_suite(
        load_suite(suite_path), tmp_path / "out", LocalExecutor(1), filters=[("system", "rfgrasp")], progress=False
    )
    (recorded,) = ResultStore(outcome.results_path).results().values()
    script = Path(__file__).resolve().parents[1] / "scripts" / "trace_contacts.py"
    done = subprocess.run(
        [sys.executable, str(script), str(outcome.results_path), "M1N1", "0", "--leaves"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    end = re.fullmatch(
        r"(\w+), (\d+) contacts, (\d+) cover touches \(recorded: (\w+), (\d+) contacts, (\d+) cover touches\)",
        lines[-1],
    )
    assert end is not None, lines[-1]
    rerun = (end[1], int(end[2]), int(end[3]))
    assert rerun == (recorded.status, recorded.collisions, recorded.cover_touches), "the rerun is the recorded trial"
    assert (end[4], int(end[5]), int(end[6])) == rerun
    leaves = [line for line in lines[:-1] if re.match(r"tick \d+ \w+ (SUCCESS|FAILURE): ", line)]
    contacts = [line for line in lines[:-1] if line not in leaves]
    assert len(contacts) == recorded.collisions, "one line per contact"
    assert all(" on " in line and " during " in line for line in contacts)
    assert any(line.split()[2] == "attempt_grasp" for line in leaves), "the leaves' results, the grasp's among them"
    missing = subprocess.run(
        [sys.executable, str(script), str(outcome.results_path), "M1N1", "7"], capture_output=True, text=True
    )
    assert missing.returncode == 1 and "no trial of scenario 'M1N1', seed 7" in missing.stderr

"""Sweeps end to end with synthetic trials: local workers and Ray agree, kills and resumes lose nothing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner

from rfgrasp_bt.eval import LocalExecutor, RayExecutor, ResultStore, TrialResult, TrialSpec, load_suite, run_suite
from rfgrasp_bt.eval.cli import bench
from rfgrasp_bt.eval.summary import TIMING_HEADING

SUITE = """\
suite: tiny
description: two scenarios, two seeds, both systems, synthetic trials
seeds: {seeds}
systems:
  baseline:
    label: Baseline
    kind: synthetic
    parameters: {{grasp_success: 0.6, distance_per_occlusion: 0.8, delay: {delay}}}
  rfgrasp:
    label: RF-Grasp
    kind: synthetic
    parameters: {{grasp_success: 0.8, distance_per_occlusion: 0.3, delay: {delay}}}
scenarios:
  - {{name: M0N5, generate: {{occlusions: 0, distractors: 5}}}}
  - {{name: M3N10, generate: {{occlusions: 3, distractors: 10}}}}
"""


def write_suite(folder: Path, seeds: int = 2, delay: float = 0.0) -> Path:
    path = folder / "tiny.yaml"
    path.write_text(SUITE.format(seeds=seeds, delay=delay), encoding="utf-8")
    return path


def tables(summary_md: str) -> str:
    """The parts of a summary that do not depend on how the sweep ran: the tables before the timing."""
    body = summary_md.split(TIMING_HEADING, 1)[0]
    return "\n".join(
        line for line in body.splitlines() if not line.startswith(("Command:", "Started:", "Suite ", "Note:"))
    )


def outcomes(results_path: Path) -> dict[str, dict]:
    lines = results_path.read_text().splitlines()
    results = [TrialResult.from_dict(json.loads(line)) for line in lines]
    ids = [r.trial_id for r in results]
    assert len(ids) == len(set(ids)), "a trial is stored twice"
    return {r.trial_id: r.outcome() for r in results}


@pytest.mark.xdist_group("ray")  # one Ray cluster at a time on the machine, under pytest-xdist
def test_two_local_workers_and_ray_give_identical_trials(tmp_path: Path) -> None:
    suite = load_suite(write_suite(tmp_path))
    specs = suite.trials()
    assert len(specs) == 8  # 2 systems x 2 scenarios x 2 seeds

    inline = run_suite(suite, tmp_path / "inline", LocalExecutor(1), progress=False)
    local = run_suite(suite, tmp_path / "local", LocalExecutor(2), progress=False)

    import ray

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = run_suite(suite, tmp_path / "ray", RayExecutor(), progress=False)
    finally:
        ray.shutdown()

    expected = outcomes(inline.results_path)
    assert set(expected) == {s.trial_id for s in specs}
    assert outcomes(local.results_path) == expected
    assert outcomes(on_ray.results_path) == expected
    assert tables(local.summary_path.read_text()) == tables(inline.summary_path.read_text())
    assert tables(on_ray.summary_path.read_text()) == tables(inline.summary_path.read_text())
    assert on_ray.figure_path.read_bytes().startswith(b"\x89PNG")


def test_same_spec_same_result_and_seeds_differ(tmp_path: Path) -> None:
    from rfgrasp_bt.eval import run_trial

    specs = load_suite(write_suite(tmp_path, seeds=3)).trials(filters=[("system", "baseline"), ("scenario", "M3N10")])
    first = [run_trial(s).outcome() for s in specs]
    assert [run_trial(s.to_dict()).outcome() for s in specs] == first
    assert len({r["travelled_distance"] for r in first}) == 3


class _InterruptAfter:
    """An executor that delivers ``k`` trials and then is interrupted (Ctrl-C)."""

    def __init__(self, k: int) -> None:
        self.k = k
        self.inner = LocalExecutor(1)

    def run(self, specs: list[TrialSpec], out_dir: str, record: bool) -> Iterator[TrialResult]:
        for i, result in enumerate(self.inner.run(specs, out_dir, record)):
            if i == self.k:
                raise KeyboardInterrupt
            yield result

    def close(self) -> None:
        self.inner.close()


def test_interrupted_executor_then_resume_gives_the_same_table(tmp_path: Path) -> None:
    suite = load_suite(write_suite(tmp_path))
    reference = run_suite(suite, tmp_path / "reference", LocalExecutor(1), progress=False)

    out = tmp_path / "interrupted"
    with pytest.raises(KeyboardInterrupt):
        run_suite(suite, out, _InterruptAfter(3), progress=False)
    assert len(outcomes(out / "results.jsonl")) == 3
    assert "Trials finished: 3 of 8." in (out / "summary.md").read_text()

    with pytest.raises(Exception, match="pass --resume"):
        run_suite(suite, out, LocalExecutor(1), progress=False)

    resumed = run_suite(suite, out, LocalExecutor(2), resume=True, progress=False)
    assert (resumed.skipped, resumed.ran) == (3, 5)
    assert outcomes(out / "results.jsonl") == outcomes(reference.results_path)
    assert tables(resumed.summary_path.read_text()) == tables(reference.summary_path.read_text())

    again = run_suite(suite, out, LocalExecutor(1), resume=True, progress=False)
    assert (again.skipped, again.ran) == (8, 0)


def test_killed_cli_sweep_resumes_without_duplicates_or_losses(tmp_path: Path) -> None:
    suite_path = write_suite(tmp_path, seeds=3, delay=0.4)  # 12 trials, slow enough to kill midway
    out = tmp_path / "killed"
    command = [sys.executable, "-m", "rfgrasp_bt.eval.cli", str(suite_path), "--out", str(out), "--workers", "2"]
    proc = subprocess.Popen([*command, "--no-progress"], start_new_session=True, stderr=subprocess.DEVNULL)
    results = out / "results.jsonl"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            if results.exists() and len(results.read_text().splitlines()) >= 3:
                break
            assert proc.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its worker processes, mid-sweep
    finally:
        proc.wait(timeout=30)
    stored = len(results.read_text().splitlines())
    assert 3 <= stored < 12
    with results.open("a") as fh:  # and a line torn by the kill
        fh.write('{"trial_id": "baseline/M0N5/0-')

    done = subprocess.run([*command, "--resume", "--no-progress"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"{12 - stored} trials run, {stored} already stored" in done.stdout

    reference = run_suite(load_suite(suite_path), tmp_path / "reference", LocalExecutor(2), progress=False)
    assert outcomes(results) == outcomes(reference.results_path)
    assert tables((out / "summary.md").read_text()) == tables(reference.summary_path.read_text())


def test_cli_runs_writes_outputs_and_refuses_to_mix_sweeps(tmp_path: Path) -> None:
    suite_path = write_suite(tmp_path)
    out = tmp_path / "cli"
    runner = CliRunner()
    first = runner.invoke(bench, [str(suite_path), "--out", str(out), "--no-progress", "--filter", "system=rfgrasp"])
    assert first.exit_code == 0, first.output
    assert "4 trials run, 0 already stored" in first.output
    summary = (out / "summary.md").read_text()
    assert "| RF-Grasp |" in summary and "| Baseline |" not in summary
    assert "--filter system=rfgrasp" in summary
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["finished"] == 4 and len(manifest["sessions"]) == 1

    refused = runner.invoke(bench, [str(suite_path), "--out", str(out), "--no-progress"])
    assert refused.exit_code == 2
    assert "results exist already: pass --resume" in refused.output

    widened = runner.invoke(bench, [str(suite_path), "--out", str(out), "--no-progress", "--resume", "--seeds", "3"])
    assert widened.exit_code == 0, widened.output
    assert "8 trials run, 4 already stored" in widened.output
    assert len(ResultStore(out / "results.jsonl")) == 12
    assert len(json.loads((out / "manifest.json").read_text())["sessions"]) == 2

    bad_filter = runner.invoke(bench, [str(suite_path), "--filter", "colour=green"])
    assert bad_filter.exit_code == 2
    assert "bad filter" in bad_filter.output

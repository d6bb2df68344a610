"""results.jsonl: durable appends, no duplicates, a torn last line dropped, a corrupt middle line refused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rfgrasp_bt.errors import InputError
from rfgrasp_bt.eval import ResultStore, TrialSpec, run_trial


def spec(seed: int) -> TrialSpec:
    return TrialSpec(
        suite="t",
        system="rfgrasp",
        label="RF-Grasp",
        kind="synthetic",
        scenario_name="M1N1",
        scenario={"generate": {"occlusions": 1, "distractors": 1}},
        seed=seed,
    )


def test_appends_are_lines_and_reload_keeps_each_trial_once(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    results = [run_trial(spec(i)) for i in range(3)]
    with ResultStore(path) as store:
        for r in results:
            store.append(r)
        store.append(results[0])  # a second delivery of the same trial is ignored
        assert len(path.read_text().splitlines()) == 3  # on disk before close
    reloaded = ResultStore(path)
    assert list(reloaded.results()) == [r.trial_id for r in results]
    assert reloaded.results()[results[1].trial_id] == results[1]


def test_a_torn_last_line_is_dropped_and_its_trial_reruns(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    first, second = run_trial(spec(0)), run_trial(spec(1))
    path.write_text(json.dumps(first.to_dict()) + "\n" + json.dumps(second.to_dict())[:40])
    store = ResultStore(path)
    assert first.trial_id in store and second.trial_id not in store
    assert path.read_text() == json.dumps(first.to_dict()) + "\n"
    store.append(second)
    store.close()
    assert len(ResultStore(path)) == 2


def test_a_complete_last_line_without_newline_is_kept(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    first = run_trial(spec(0))
    path.write_text(json.dumps(first.to_dict()))
    assert first.trial_id in ResultStore(path)
    assert path.read_text().endswith("\n")


def test_a_corrupt_line_in_the_middle_is_refused_with_its_line(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    good = json.dumps(run_trial(spec(0)).to_dict())
    path.write_text(f"{good}\nnot json\n{good}\n")
    with pytest.raises(InputError, match=r"results.jsonl:2:1: not a trial result line"):
        ResultStore(path)


def test_a_crashing_trial_is_a_stored_failure(tmp_path: Path) -> None:
    crashing = TrialSpec(**{**spec(0).to_dict(), "parameters": {"crash": True}})
    result = run_trial(crashing)
    assert (result.completed, result.status) == (False, "ERROR")
    assert "RuntimeError: synthetic crash requested" in (result.failure or "")

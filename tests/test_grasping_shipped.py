"""The models shipped in rfgrasp_bt/models: loadable, documented, and good at grasping on held-out scenes."""

from __future__ import annotations

import csv
import json

import pytest
import torch

from rfgrasp_bt.grasping.checkpoint import load_checkpoint
from rfgrasp_bt.grasping.evaluation import evaluate_policy
from rfgrasp_bt.grasping.policy import load_policy, shipped_model_path
from rfgrasp_bt.grasping.scenes import HELD_OUT_SEED

torch.set_num_threads(1)


@pytest.mark.parametrize("attention", ["rf", "color"])
def test_shipped_model_loads_and_says_how_it_was_made(attention: str) -> None:
    path = shipped_model_path(attention)
    payload = load_checkpoint(path)
    assert payload["attention"] == attention and payload["iteration"] > 0
    info = json.loads(path.with_suffix(".json").read_text())
    assert info["command"].startswith("rfgrasp train-grasp") and f"--attention {attention}" in info["command"]
    assert info["sha256"] == payload["sha256"] and info["iterations"] == payload["iteration"]
    with path.with_name(info["training_log"]).open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == payload["iteration"]
    assert path.stat().st_size < 5_000_000


#: (scene family, observation, attempts, least success): the shipped RF model measured 29/30 and 18/80 here. The
#: search scenes get 80 attempts: a scene's attempts after the first whose outcome a change moves all differ, so
#: short counts swing. Over 20, grasps 1 mm higher moved 7/20 -> 6/20 (over 40 both 10/40); the stop on a deflected
#: descent moved the first 40 from 10 to 7 and all 80 from 20 to 18 (41-80: 10 -> 11).
HELD_OUT = {
    "piles-overhead": ("piles", "overhead", 30, 0.80),
    "search-wrist": ("search", "wrist", 80, 0.15),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(HELD_OUT))
def test_shipped_rf_model_grasps_the_target_or_what_covers_it_on_held_out_scenes(case: str) -> None:
    scenes, observation, attempts, least = HELD_OUT[case]
    result = evaluate_policy(
        load_policy("rf"), attempts=attempts, first_seed=HELD_OUT_SEED, scenes=scenes, observation=observation
    )
    print(f"shipped rf model, {case}: grasp success {result.success_rate:.1%} {result.as_dict()}")
    assert result.attempts == attempts
    assert result.success_rate >= least


def test_the_shipped_models_were_fine_tuned_on_the_search_scenes_from_a_recorded_first_stage() -> None:
    for attention in ("rf", "color"):
        info = json.loads(shipped_model_path(attention).with_suffix(".json").read_text())
        assert (info["scene_family"], info["observation"]) == ("search", "wrist")
        first = info["fine_tuned_from"]
        assert first["command"].startswith(f"rfgrasp train-grasp --attention {attention}")
        assert len(first["sha256"]) == 64
        assert shipped_model_path(attention).with_name(f"grasp_{attention}_piles_training.csv").is_file()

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


@pytest.mark.slow
def test_shipped_rf_model_grasps_the_target_or_what_covers_it_on_held_out_scenes() -> None:
    result = evaluate_policy(load_policy("rf"), attempts=30, first_seed=HELD_OUT_SEED)
    print(
        f"shipped rf model: grasp success {result.success_rate:.1%} over {result.attempts} attempts {result.as_dict()}"
    )
    assert result.attempts == 30
    assert result.success_rate >= 0.70

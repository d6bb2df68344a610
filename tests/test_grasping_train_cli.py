"""``rfgrasp train-grasp`` end to end: a tiny run, its artefacts, and a resume that continues it."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import torch
from click.testing import CliRunner

from rfgrasp_bt.cli import main
from rfgrasp_bt.grasping.checkpoint import load_checkpoint, load_network

torch.set_num_threads(1)


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def test_train_grasp_writes_checkpoints_logs_and_model_and_resumes(tmp_path: Path) -> None:
    out, model = tmp_path / "run", tmp_path / "models" / "grasp_rf.pt"
    args = [
        "train-grasp",
        "--attention",
        "rf",
        "--out",
        str(out),
        "--model",
        str(model),
        "--checkpoint-every",
        "1",
        "--max-attempts",
        "1",
    ]
    first = CliRunner().invoke(main, [*args, "--iterations", "2"])
    assert first.exit_code == 0, first.output
    assert load_checkpoint(out / "checkpoint.pt")["iteration"] == 2
    assert [r["iteration"] for r in _rows(out / "log.csv")] == ["0", "1"]

    second = CliRunner().invoke(main, [*args, "--iterations", "3", "--resume"])
    assert second.exit_code == 0, second.output
    rows = _rows(out / "log.csv")
    assert [r["iteration"] for r in rows] == ["0", "1", "2"]
    assert all(0.0 <= float(r["reward"]) <= 1.0 and float(r["loss"]) >= 0.0 for r in rows)
    assert json.loads(second.output[second.output.rindex("{") :])["iterations"] == 3

    network, payload = load_network(model)
    assert payload["attention"] == "rf" and payload["iteration"] == 3 and "optimizer" not in payload
    info = json.loads(model.with_suffix(".json").read_text())
    assert info["command"].startswith("rfgrasp train-grasp") and info["sha256"] == payload["sha256"]
    assert len(_rows(model.with_name("grasp_rf_training.csv"))) == 3

"""Checkpoints round-trip; tampered and non-weights files are refused with a clear message."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest
import torch

from rfgrasp_bt.errors import InputError
from rfgrasp_bt.grasping.checkpoint import CheckpointError, load_checkpoint, load_network, save_checkpoint
from rfgrasp_bt.grasping.network import GraspQNetwork
from rfgrasp_bt.grasping.policy import load_policy

torch.set_num_threads(1)


class Payload:
    """Stands in for an attacker's object: unpickling a file holding it must not construct it."""

    def __reduce__(self):  # noqa: D105
        return (print, ("this would run on load",))


@pytest.fixture()
def saved(tmp_path: Path) -> tuple[Path, GraspQNetwork]:
    torch.manual_seed(0)
    network = GraspQNetwork().eval()
    path = save_checkpoint(tmp_path / "model.pt", network, "rf", iteration=12, metadata={"command": "test"})
    return path, network


def test_checkpoint_round_trip_gives_the_same_q_maps(saved: tuple[Path, GraspQNetwork]) -> None:
    path, network = saved
    loaded, payload = load_network(path)
    assert payload["iteration"] == 12 and payload["attention"] == "rf" and payload["metadata"]["command"] == "test"
    inputs = (torch.rand(1, 3, 55, 55), torch.rand(1, 1, 55, 55) * 0.05, torch.rand(1, 1, 55, 55))
    with torch.no_grad():
        assert torch.equal(network(*inputs), loaded(*inputs))
    assert not list(path.parent.glob("*.tmp"))  # the atomic write left no temporary file


def test_modified_weights_are_refused(saved: tuple[Path, GraspQNetwork]) -> None:
    path, _ = saved
    payload = torch.load(path, weights_only=True)
    name = next(iter(payload["state_dict"]))
    payload["state_dict"][name] += 0.01
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match="SHA-256.*modified"):
        load_network(path)


def test_a_pickled_object_is_refused_without_running_it(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "evil.pt"
    torch.save({"format": "rfgrasp_bt.grasp_q/1", "state_dict": Payload()}, path)
    with pytest.raises(CheckpointError, match="not a weights-only checkpoint") as info:
        load_checkpoint(path)
    assert "this would run on load" not in capsys.readouterr().out
    assert str(info.value).startswith(f"{path}:1:1: refused")
    assert isinstance(info.value, InputError)


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_plain_pickle_text_and_foreign_dicts_are_refused(tmp_path: Path) -> None:
    raw = tmp_path / "raw.pkl"
    raw.write_bytes(pickle.dumps({"a": 1}))
    text = tmp_path / "notes.pt"
    text.write_text("not a model\n")
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    for path in (raw, text):
        with pytest.raises(CheckpointError, match="unreadable|not a weights-only"):
            load_checkpoint(path)
    with pytest.raises(CheckpointError, match="not a grasp-network checkpoint"):
        load_checkpoint(foreign)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")


def test_a_policy_refuses_a_model_of_the_other_attention(saved: tuple[Path, GraspQNetwork]) -> None:
    path, _ = saved
    assert load_policy("rf", path).kind == "rf"
    with pytest.raises(ValueError, match="cannot run policy 'color'"):
        load_policy("color", path)

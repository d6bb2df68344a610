"""Training on what the robot meets at run time: search-suite layouts, wrist-camera height maps, fine-tuning."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from rfgrasp_bt.cli import main
from rfgrasp_bt.grasping.checkpoint import load_network
from rfgrasp_bt.grasping.cli import export_model
from rfgrasp_bt.grasping.environment import GraspEnvironment
from rfgrasp_bt.grasping.policy import shipped_model_path as model_path
from rfgrasp_bt.grasping.scenes import HELD_OUT_SEED, SCENE_FAMILIES, scene_for
from rfgrasp_bt.grasping.training import TrainingOptions, TrainingRun

torch.set_num_threads(1)


def test_search_scenes_are_seeded_varied_and_put_the_target_beside_boxes_and_dividers() -> None:
    scenes = [scene_for("search", seed) for seed in range(12)]
    assert scene_for("search", 3) == scenes[3], "the same seed, the same scene"
    assert scene_for("search", HELD_OUT_SEED) not in scenes
    occluders = [len(s["occluders"]) for s in scenes]
    assert min(occluders) <= 1 and max(occluders) >= 4, occluders
    kinds = {o["kind"] for s in scenes for o in s["occluders"]}
    assert kinds == {"box", "divider"}
    for scene in scenes:
        target = next(o for o in scene["objects"] if o.get("tag", {}).get("epc") == scene["targets"][0])
        if scene["occluders"]:  # beside one of them: within a box's reach of its centre
            gaps = [np.hypot(*np.subtract(target["position"], o["position"])) for o in scene["occluders"]]
            assert min(gaps) < 0.25, (scene["name"], gaps)


def test_an_unknown_scene_family_names_the_valid_ones() -> None:
    with pytest.raises(ValueError, match="unknown scene family 'shelf'; choose one of piles, search"):
        scene_for("shelf", 0)
    assert set(SCENE_FAMILIES) == {"piles", "search"}


def test_wrist_observations_come_from_camera_views_that_see_the_target() -> None:
    env = GraspEnvironment("rf", scenes="search", observation="wrist")
    try:
        env.reset(HELD_OUT_SEED + 2)
        start_camera = env.world.robot.camera_pose()
        crop = env.observe()
        assert crop is not None and env.tag is not None
        moved = np.linalg.norm(env.world.robot.camera_pose()[:3, 3] - start_camera[:3, 3])
        assert moved > 0.05, "the arm went to look: the views are the wrist camera's, not an overhead one"
        truth = env.world.ground_truth.tag_position(env.target_epc)
        maps = env.heightmaps
        assert maps is not None
        assert maps.highest_along(truth[:2], truth[:2], 0.02) > 0.02, "the target stands out in the fused map"
    finally:
        env.close()


def test_fine_tuning_starts_from_the_given_model_and_records_it(tmp_path: Path) -> None:
    shipped = model_path("rf")
    options = TrainingOptions(attention="rf", iterations=1, scenes="search", observation="wrist")
    options.init_model = str(shipped)
    run = TrainingRun(tmp_path / "run", options)
    original, payload = load_network(shipped)
    for name, tensor in original.state_dict().items():
        assert torch.equal(tensor, run.network.state_dict()[name]), name
    model = tmp_path / "grasp_rf.pt"
    export_model(run, model, "rfgrasp train-grasp --init-model ...")
    info = json.loads(model.with_suffix(".json").read_text())
    assert info["fine_tuned_from"]["sha256"] == payload["sha256"]
    assert info["fine_tuned_from"]["command"].startswith("rfgrasp train-grasp")
    assert info["scene_family"] == "search" and info["observation"] == "wrist"


def test_fine_tuning_refuses_a_model_of_the_other_attention(tmp_path: Path) -> None:
    args = ["train-grasp", "--attention", "rf", "--out", str(tmp_path), "--iterations", "1"]
    result = CliRunner().invoke(main, [*args, "--init-model", str(model_path("color"))])
    assert result.exit_code != 0
    assert "a color model, not rf" in str(result.exception or result.output)


def test_eval_grasp_reports_success_collisions_and_what_it_ran_on() -> None:
    args = ["eval-grasp", "--policy", "heuristic", "--attempts", "2", "--max-attempts", "2", "--json"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    figures = json.loads(result.output.strip().splitlines()[-1])
    assert figures["attempts"] == 2 and 0 <= figures["successes"] <= 2 and figures["collisions"] >= 0
    ran_on = (figures["scene_family"], figures["observation"], figures["first_seed"])
    assert ran_on == ("search", "wrist", HELD_OUT_SEED)

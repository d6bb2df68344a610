"""Scenario files and the generator: shipped files load, seeds reproduce, bad files say where."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from rfgrasp_bt.cli import main
from rfgrasp_bt.errors import InputError
from rfgrasp_bt.interfaces import Place
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.sim.scenarios import PAPER_GRID, TARGET_EPC, bundled, generate
from rfgrasp_bt.sim.world import SimWorld


def _snapshot(world) -> tuple[dict, np.ndarray]:
    poses = world.ground_truth.object_poses()
    return poses, world.camera.capture().rgb


def test_the_four_shipped_scenarios_load():
    names = set(bundled())
    assert {"single_target", "soft_cover", "multi_pile", "prioritized_sorting"} <= names
    for name in sorted(names):
        with load_world(name, seed=0) as world:
            assert world.spec.targets, name
            for epc in world.spec.targets:
                assert epc in world.tag_objects
            assert "set_aside" in world.places()
            assert world.metrics()["collisions"] == 0


def test_multi_pile_has_two_boxes_of_five_items_and_obstacles():
    with load_world("multi_pile", seed=0) as world:
        places = world.places()
        for box in ("box_a", "box_b"):
            inside = [n for n, T in world.ground_truth.object_poses().items() if places[box].contains(T[:3, 3])]
            assert len(inside) == 5, (box, inside)
        assert len(world.spec.occluders) >= 2


def test_the_same_seed_builds_an_identical_world_and_another_seed_a_different_pile():
    a, b, c = (load_world("multi_pile", seed=s) for s in (3, 3, 4))
    try:
        poses_a, image_a = _snapshot(a)
        poses_b, image_b = _snapshot(b)
        poses_c, _ = _snapshot(c)
        assert poses_a.keys() == poses_b.keys()
        for name in poses_a:
            np.testing.assert_array_equal(poses_a[name], poses_b[name])
        np.testing.assert_array_equal(image_a, image_b)
        assert [a.rfid.locate(TARGET_EPC).position.tolist() for _ in range(5)] == [
            b.rfid.locate(TARGET_EPC).position.tolist() for _ in range(5)
        ]
        moved = max(np.abs(poses_a[n][:3, 3] - poses_c[n][:3, 3]).max() for n in poses_a if n.startswith("heap"))
        assert moved > 0.005
    finally:
        for w in (a, b, c):
            w.close()


def test_the_fixed_start_generator_is_deterministic_and_covers_the_paper_grid():
    for m, n in PAPER_GRID:
        first = generate(occlusions=m, distractors=n, seed=11, start="fixed")
        assert first == generate(occlusions=m, distractors=n, seed=11, start="fixed")
        assert len(first["occluders"]) == m
        count = len(first["objects"]) - 1 + sum(p["count"] for p in first["piles"])
        assert count == n
        assert generate(occlusions=m, distractors=n, seed=12, start="fixed") != first
    with pytest.raises(ValueError, match="target_occlusion"):
        generate(occlusions=1, distractors=1, target_occlusion="half", start="fixed")
    with pytest.raises(ValueError, match="start must be one of hidden, fixed"):
        generate(occlusions=1, distractors=1, start="random")


@pytest.mark.parametrize("occlusion", ["partial", "full"])
def test_fixed_start_targets_are_occluded_as_asked_and_an_occluder_is_in_view(occlusion):
    for m, n in PAPER_GRID[1:]:
        for seed in range(2):
            scenario = generate(occlusions=m, distractors=n, seed=seed, target_occlusion=occlusion, start="fixed")
            with load_world(scenario, seed=seed) as world:
                world.camera.capture()
                visible = world.ground_truth.visible_pixels("target")
                assert world.ground_truth.visible_pixels("occluder_0") > 1000
                assert world.metrics()["collisions"] == 0
                target = world.ground_truth.object_pose("target")
                assert target[2, 3] < 0.1  # resting on the table, not thrown around
            # The same target seen without its occluders: how much of it the occluders hide.
            scenario["occluders"] = []
            with load_world(scenario, seed=seed) as clear:
                clear.camera.capture()
                unoccluded = clear.ground_truth.visible_pixels("target")
            if occlusion == "full":
                assert visible == 0, (m, n, seed)
            else:
                assert 0 < visible < 0.9 * unoccluded, (m, n, seed, visible, unoccluded)


BAD = """\
name: broken
robot:
  start_joints: [0, 0, 0]
objects:
  - name: a
    shape: sphere
    size: [0.05, 0.05, 0.05]
    position: [0.1, 0.2]
  - name: a
    shape: box
    size: [0.05, -0.05, 0.05]
    position: [1.5, 0.0]
    color: green
    tag: {epc: X-1}
    colour: red
occluders:
  - {kind: wall, position: [0, 0]}
targets: [NOPE]
"""


def test_a_malformed_scenario_reports_every_problem_with_path_line_col(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(BAD)
    with pytest.raises(InputError) as info:
        load_world(path)
    messages = [str(p) for p in info.value.problems]
    where = {(p.line, p.col) for p in info.value.problems}
    assert all(m.startswith(f"{path}:") for m in messages)
    assert (3, 17) in where  # start_joints
    assert (6, 12) in where  # sphere
    assert (9, 11) in where  # duplicate name
    assert (11, 11) in where  # negative size
    assert (12, 15) in where  # off the table
    assert (13, 12) in where  # green but not a target
    assert (15, 5) in where  # no key 'colour'
    assert (17, 12) in where  # occluder kind
    assert (18, 11) in where  # unknown target EPC
    assert any("has no 'colour'; did you mean 'color'? (valid: color, mass, name," in m for m in messages)


def test_a_yaml_syntax_error_is_located(tmp_path):
    path = tmp_path / "syntax.yaml"
    path.write_text("name: x\nobjects: [\n")
    with pytest.raises(InputError) as info:
        load_world(path)
    assert str(info.value).startswith(f"{path}:")


def test_cli_show_scenario_exits_2_on_a_bad_file_and_renders_good_ones(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(BAD)
    runner = CliRunner()
    result = runner.invoke(main, ["show-scenario", str(bad), "--out", str(tmp_path / "x.png")])
    assert result.exit_code == 2
    assert f"{bad}:6:12:" in result.output
    assert "Traceback" not in result.output

    png = tmp_path / "scene.png"
    result = runner.invoke(main, ["show-scenario", str(bundled()["soft_cover"]), "--out", str(png)])
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    rrd = tmp_path / "scene.rrd"
    result = runner.invoke(main, ["show-scenario", str(bundled()["single_target"]), "--out", str(rrd)])
    assert result.exit_code == 0, result.output
    assert rrd.stat().st_size > 10_000

    result = runner.invoke(main, ["show-scenario", str(bundled()["single_target"]), "--out", str(tmp_path / "x.jpg")])
    assert result.exit_code == 2


def test_cli_run_exits_2_on_a_bad_scenario(tmp_path):
    tree = Path(__file__).parents[1] / "trees" / "single_target.yaml"
    bad = tmp_path / "bad.yaml"
    bad.write_text(BAD)
    result = CliRunner().invoke(main, ["run", str(tree), "--scenario", str(bad)])
    assert result.exit_code == 2
    assert f"{bad}:3:17:" in result.output


def _assert_arm_masked(world: SimWorld, joints: list[float], in_view: float) -> None:
    """With the arm at ``joints`` and at least ``in_view`` of the frame on it, the frame a skill fuses has no return
    on the arm and keeps the scene."""
    from rfgrasp_bt.skill import SkillContext

    world.robot.reset_joints(np.array(joints))
    raw = world.camera.capture()
    own = world.camera.last_segmentation == world.robot.body_id
    scene = (raw.depth > 0) & ~own
    assert (own & (raw.depth > 0)).mean() > in_view, "the arm is in view"
    masked = SkillContext(world).capture()
    assert not np.any((masked.depth > 0) & own), "no return left on the arm"
    assert ((masked.depth > 0) & scene).sum() >= 0.9 * scene.sum(), "the scene around it stays"


def test_the_frames_skills_fuse_leave_out_the_arm_in_view() -> None:
    """Stress soft_cover seed 181 starts elbow-low: in 33 of its 48 frames the wrist camera saw its own forearm
    (up to a quarter of the frame), which the map took for an obstacle and the cover grasp for the highest fold
    (three grasps at 30-41 cm). The joints are those of one such frame."""
    from rfgrasp_bt.sim.scenarios import generate_stress

    with load_world(generate_stress("soft_cover", seed=181), seed=181) as world:
        _assert_arm_masked(world, [-1.3197, -3.2372, 1.8184, 2.9897, 1.5708, -6.0321], in_view=0.05)


def test_the_frames_skills_fuse_leave_out_the_base_and_shoulder_in_view() -> None:
    """Stress multi_pile seed 468: looking back over the base for a tag behind it, the wrist camera saw its own
    shoulder (13,000 returns, a sixth of the frame); fused, it stood next to the upper arm, every route to a view of
    the tag met it, and the search stalled out. The joints are those of the stalled search."""
    from rfgrasp_bt.sim.scenarios import generate_stress

    with load_world(generate_stress("multi_pile", seed=468), seed=468) as world:
        _assert_arm_masked(world, [-1.46, -2.40, 2.49, -1.02, -2.26, 1.55], in_view=0.1)


def test_an_item_is_released_over_a_bin_high_enough_for_the_forearm_to_clear_its_wall() -> None:
    """Stress sorting 683: the carry to a bin near the base left the arm on a folded branch whose forearm runs
    below the tool; lowered to the usual release height (14 cm over the rim) the forearm met the bin's wall. The
    release is raised until the upper arm and forearm keep ARM_CLEARANCE from the bin, on the branch the arm is on."""
    from rfgrasp_bt.motion import release_height_clear_of, top_down_pose
    from rfgrasp_bt.motion.links import ARM_CLEARANCE
    from rfgrasp_bt.motion.poses import tool_yaw
    from rfgrasp_bt.sim.scenarios import generate_stress

    with load_world(generate_stress("prioritized_sorting", seed=683), seed=683) as world:
        folded = np.array([5.17, -3.61, 1.63, 0.41, -1.57, 5.36])  # over the bin, as the carry left it
        world.robot.reset_joints(folded)
        place = world.places()["bin"]
        spot = world.robot.tool_pose()[:3, 3]
        usual = float(place.center[2]) + 0.14
        height = release_height_clear_of(world.robot, spot, usual, place)
        assert usual + 0.02 <= height < 0.38, "raised, not left at the carry height"
        for level, clear in ((usual, False), (height, True)):
            q = world.robot.solve_ik(
                top_down_pose((spot[0], spot[1], level), tool_yaw(world.robot.tool_pose())), folded
            )
            assert q is not None
            assert _forearm_clears(q, place, ARM_CLEARANCE) is clear, level


def _forearm_clears(q: np.ndarray, place: Place, clearance: float) -> bool:
    from rfgrasp_bt.motion.carry import walls_distance
    from rfgrasp_bt.motion.links import link_clearances

    return bool(np.all(link_clearances(walls_distance(place), ("upper_arm", "forearm"))(q) >= clearance))

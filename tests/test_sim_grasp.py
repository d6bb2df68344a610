"""The gripper picks up and lifts each block type; a soft cover can be picked up by a fold."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from rfgrasp_bt.motion import top_down_pose
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.sim.scripted import scripted_pick

TRIALS = 20


def _trial_scenario(shape: str, rng: np.random.Generator) -> tuple[dict, float]:
    """One block of the given shape at a random place, size and yaw; returns (scenario, closing angle)."""
    if shape == "box":
        size = [round(float(v), 3) for v in rng.uniform(0.035, 0.065, 3)]
    elif shape == "cylinder":
        size = [round(float(rng.uniform(0.035, 0.065)), 3), round(float(rng.uniform(0.04, 0.08)), 3)]
    else:
        size = [round(float(rng.uniform(0.045, 0.07)), 3), round(float(rng.uniform(0.04, 0.06)), 3), 0.04]
    x, y = float(rng.uniform(-0.25, 0.35)), float(rng.uniform(-0.45, 0.45))
    if math.hypot(x + 0.1, y) < 0.25:
        y = math.copysign(0.3, y)
    yaw = float(rng.uniform(-90, 90))
    # Boxes close across their narrower side, prisms across their two parallel triangular ends.
    across = 0.0 if shape == "prism" or (shape == "box" and size[0] <= size[1]) else math.pi / 2
    scenario = {
        "name": f"pick_{shape}",
        "objects": [
            {
                "name": "block",
                "shape": shape,
                "size": size,
                "position": [x, y],
                "yaw_deg": yaw,
                "color": "red",
                "mass": float(rng.uniform(0.05, 0.3)),
                "tag": {"epc": "E-PICK"},
            }
        ],
    }
    return scenario, math.radians(yaw) + across


@pytest.mark.slow  # 60 picks: about a minute on two cores
@pytest.mark.parametrize("shape", ["box", "cylinder", "prism"])
def test_each_block_type_is_picked_and_lifted_in_19_of_20_seeded_trials(shape):
    rng = np.random.default_rng({"box": 1, "cylinder": 2, "prism": 3}[shape])
    lifted = 0
    for trial in range(TRIALS):
        scenario, angle = _trial_scenario(shape, rng)
        with load_world(scenario, seed=trial, joint_speed_scale=1.0, linear_speed=0.2) as world:
            start = world.ground_truth.object_pose("block")[:3, 3]
            motions_ok = scripted_pick(world, "block", angle)
            for _ in range(10):  # hold it up for half a second
                world.step()
            held = world.ground_truth.is_lifted("E-PICK")
            raised = world.ground_truth.object_pose("block")[2, 3] - start[2]
            lifted += int(motions_ok and held and raised > 0.1)
    assert lifted >= 19, f"{shape}: lifted {lifted}/{TRIALS}"


def test_grasp_contacts_are_not_collisions_but_hitting_the_table_is():
    scenario, angle = _trial_scenario("box", np.random.default_rng(5))
    with load_world(scenario, seed=0) as world:
        assert scripted_pick(world, "block", angle)
        assert world.metrics()["collisions"] == 0
        # Now drive the tool through the table top.
        pose = world.robot.tool_pose()
        pose[2, 3] = -0.05
        world.robot.command_tool_pose(pose, linear=True)
        world.run_until_motion_done(timeout=4.0)
        assert world.metrics()["collisions"] >= 1
        assert any(other == "table" for _, _, other in world.ground_truth.collision_log)


def test_a_link_touching_the_item_in_the_jaws_is_no_collision():
    """The load is not an obstacle: a carried cover's loose plates swing against the forearm, a tall item
    held low reaches up to the palm. Here the jaws hold a tall block and the palm is pressed onto its top."""
    block = {"name": "block", "shape": "box", "size": [0.04, 0.04, 0.14], "position": [0.3, 0.2], "color": "red"}
    with load_world({"name": "tall_block", "objects": [block]}, seed=0) as world:
        robot, truth = world.robot, world.ground_truth
        top = truth.object_pose("block")[:3, 3] + [0.0, 0.0, 0.07]
        robot.command_gripper(robot.gripper.stroke)
        assert robot.command_tool_pose(top_down_pose(top + [0.0, 0.0, 0.1], 0.0))
        assert world.run_until_motion_done(8.0)
        assert robot.command_tool_pose(top_down_pose(top - [0.0, 0.0, 0.03], 0.0), linear=True)
        world.run_until_motion_done(8.0)
        robot.command_gripper(0.0)
        world.run_until_motion_done(8.0)
        assert "block" in truth.held_objects()
        assert robot.command_tool_pose(top_down_pose(top - [0.0, 0.0, 0.07], 0.0), linear=True)  # palm onto the top
        world.run_until_motion_done(3.0)
        palm = robot.link_index["gripper_palm"]
        contacts = p.getContactPoints(bodyA=robot.body_id, linkIndexA=palm, physicsClientId=world.client)
        touching = {world.body_names.get(c[2]) for c in contacts}
        assert "block" in touching
        assert "block" in truth.held_objects()
        assert world.metrics()["collisions"] == 0


def test_a_link_touching_a_soft_cover_is_a_cover_touch_not_a_collision():
    """Stress soft_cover 375's start, the item under the cover left out: the cover drapes over a 22.5 cm divider
    and the palm rests against its edge. A cloth yields where a box would stop the arm: counted apart."""
    scene = {
        "name": "cover_on_a_divider",
        "objects": [
            {
                "name": "item",
                "shape": "prism",
                "size": [0.059, 0.059, 0.031],
                "position": [0.294, -0.045],
                "yaw_deg": -60.7,
                "color": "red",
            }
        ],
        "occluders": [
            {
                "kind": "divider",
                "name": "divider",
                "position": [0.259, -0.004],
                "size": [0.02, 0.14, 0.225],
                "yaw_deg": -60.7,
            }
        ],
        "covers": [{"name": "cover", "position": [0.254, -0.059], "size": [0.317, 0.249], "yaw_deg": 39.1}],
        "robot": {"start_joints": [-0.845156, -1.507838, 2.374212, -2.408579, -1.86553, -0.912731]},
    }
    with load_world(scene, seed=0) as world:
        for _ in range(3):
            world.step()
        metrics, truth = world.metrics(), world.ground_truth
        assert metrics["cover_touches"] >= 1
        assert {(link, other) for _, link, other in truth.cover_touch_log} == {("gripper_palm", "cover")}
        assert metrics["collisions"] == 0 and truth.collision_log == []


def test_soft_cover_is_picked_by_a_fold_and_set_aside():
    with load_world("soft_cover", seed=0) as world:
        robot = world.robot
        world.camera.capture()
        assert world.ground_truth.visible_pixels("target") == 0  # the cover hides the target
        plate = world.ground_truth.cover_poses()["cover"][2]  # on top of the covered objects
        start_z = plate[2, 3]
        ridge_top = plate[:3, 3] + plate[:3, 2] * 0.02
        angle = math.atan2(plate[1, 0], plate[0, 0])  # close across the fold ridge (the plate's x)
        robot.command_gripper(robot.gripper.stroke)
        assert robot.command_tool_pose(top_down_pose(ridge_top + [0, 0, 0.1], angle))
        assert world.run_until_motion_done(8.0)
        assert robot.command_tool_pose(top_down_pose(ridge_top - [0, 0, 0.004], angle), linear=True)
        world.run_until_motion_done(8.0)
        robot.command_gripper(0.0)
        world.run_until_motion_done(8.0)
        assert robot.command_tool_pose(top_down_pose(ridge_top + [0, 0, 0.2], angle), linear=True)
        world.run_until_motion_done(8.0)
        assert "cover" in world.ground_truth.held_objects()
        assert world.ground_truth.cover_poses()["cover"][2][2, 3] > start_z + 0.1
        place = world.places()["set_aside"]
        assert robot.command_tool_pose(top_down_pose(place.center + [0, 0, 0.2], angle))
        world.run_until_motion_done(10.0)
        # Lowered before the jaws open, as set_aside does: dropped from 20 cm a cloth lands where it swings to.
        assert robot.command_tool_pose(top_down_pose(place.center + [0, 0, 0.14], angle), linear=True)
        world.run_until_motion_done(8.0)
        robot.command_gripper(robot.gripper.stroke)
        for _ in range(40):
            world.step()
        centres = np.array([T[:3, 3] for T in world.ground_truth.cover_poses()["cover"]])
        assert np.linalg.norm(centres.mean(axis=0)[:2] - place.center[:2]) < 0.15
        # With the cover gone, the camera sees the target from above.
        above = world.ground_truth.object_pose("target")[:3, 3] + [0.0, -0.075, 0.35]
        assert robot.command_tool_pose(top_down_pose(above, 0.0))
        world.run_until_motion_done(10.0)
        world.camera.capture()
        assert world.ground_truth.visible_pixels("target") > 100

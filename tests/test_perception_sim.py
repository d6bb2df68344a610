"""WorkspaceMap on real wrist-camera frames of the pybullet world (sim/scenarios/single_target.yaml).

The map and the target region are driven by the simulated RF reader's estimate; ground truth only
checks the outcome.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from synthetic_scenes import Box, look_at

from rfgrasp_bt.kinematics import UR5E
from rfgrasp_bt.perception import WorkspaceMap, sees_green_target
from rfgrasp_bt.sim import SimWorld, load_world

SCENARIO = Path(__file__).resolve().parents[1] / "sim" / "scenarios" / "single_target.yaml"
TARGET_EPC = "E200-0000-0001"
#: big_box of single_target.yaml: 0.12 x 0.22 x 0.22 m at (0.08, 0.10).
BIG_BOX = Box.on_table((0.08, 0.10), (0.12, 0.22, 0.22))


@pytest.fixture()
def world() -> Iterator[SimWorld]:
    sim = load_world(SCENARIO, seed=0)
    yield sim
    sim.close()


def _move_camera_to(world: SimWorld, eye: np.ndarray, target: np.ndarray) -> None:
    camera_pose = look_at(eye, target)
    tool_pose = camera_pose @ np.linalg.inv(UR5E.flange_to_camera) @ UR5E.flange_to_tool
    q = world.robot.solve_ik(tool_pose)
    assert q is not None, f"no IK for a camera at {eye}"
    world.robot.command_joints(q)
    assert world.run_until_motion_done()


def test_wrist_frames_of_single_target(world: SimWorld) -> None:
    tag = world.rfid.locate(TARGET_EPC)
    assert tag is not None
    world_map = WorkspaceMap()
    first = world.camera.capture()
    world_map.integrate(first)

    regions = world_map.occluded_regions(tag.position)
    target = world_map.target_region(tag.position)
    assert target is not None and target is regions[0]  # the big box's shadow is the largest region
    eye = first.T_world_camera[:3, 3]
    assert BIG_BOX.ray_entry(eye, target.mean - eye) < 1.0  # behind the big box from the camera
    assert sees_green_target(first)  # the target is half hidden: the baseline sees enough green

    before = world_map.termination(tag.position)
    _move_camera_to(world, tag.position + np.array([0.0, 0.0, 0.50]), tag.position)  # look down at the tag
    world_map.integrate(world.camera.capture())
    after = world_map.termination(tag.position)
    assert after.trace < before.trace
    assert after.visible_fraction > before.visible_fraction
    assert after.done

    maps = world_map.heightmaps()
    truth = world.ground_truth.tag_position(TARGET_EPC)
    row, col = maps.world_to_pixel(truth[:2])
    assert maps.height[row, col] == pytest.approx(0.05, abs=world_map.voxel_size)
    top = maps.world_to_pixel(np.array([0.08, 0.10]))
    assert maps.height[top[0], top[1]] == pytest.approx(0.22, abs=world_map.voxel_size)

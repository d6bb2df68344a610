"""The other wrist configuration: a grasp beside a box under the wrist turns into it above the grasp, descends in it."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from functools import partial

import numpy as np
import pytest
from voxel_cubes import voxel_cube

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.grasping.clearance import arm_reaches, links_clear
from rfgrasp_bt.kinematics import arm_spheres, sphere_centres, tool_pose
from rfgrasp_bt.motion import GraspPrimitive, top_down_pose
from rfgrasp_bt.motion.links import ALL_SPHERES, ARM_CLEARANCE, link_clearances
from rfgrasp_bt.motion.wrist import wrist_turn

GRASP = np.array([0.28, 0.40, 0.03])
YAW = 0.3


@pytest.fixture()
def world() -> Iterator[object]:
    from rfgrasp_bt.sim.world import load_world

    world = load_world({"name": "wrist_turn_test", "targets": [], "objects": []}, seed=0)
    yield world
    world.close()


def _wrist1(q: np.ndarray) -> np.ndarray:
    return sphere_centres(q, WORKSPACE.base_pose(), spheres=tuple(s for s in arm_spheres() if s.name == "wrist1"))[0]


def _box_under_the_wrist(robot: object) -> tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]:
    q = robot.solve_ik(top_down_pose(GRASP, YAW))  # type: ignore[attr-defined]
    assert q is not None
    return q, voxel_cube(_wrist1(q) - [0.0, 0.0, 0.08])  # a box top 5 cm under the first wrist joint's centre


def test_a_box_under_the_wrist_turns_the_grasp_into_the_other_wrist_configuration(world: object) -> None:
    robot = world.robot  # type: ignore[attr-defined]
    near, box = _box_under_the_wrist(robot)
    assert not links_clear(box, wrist=True)(near)
    turn = wrist_turn(robot, box, GRASP, YAW, lowest=0.12)
    assert turn is not None
    grasp = tool_pose(turn.joints, robot.base_pose)
    np.testing.assert_allclose(grasp[:3, 3], GRASP, atol=1e-4)
    np.testing.assert_allclose(grasp[:3, 2], [0.0, 0.0, -1.0], atol=1e-4)
    assert np.linalg.norm(_wrist1(turn.joints)[:2] - _wrist1(near)[:2]) > 0.15, "the wrist stands across the tool"
    assert links_clear(box, wrist=True)(turn.joints)
    assert math.sin(turn.joints[4]) * math.sin(near[4]) < 0, "the other wrist-2 sign"
    # The turn itself, a joint line at that height, keeps every link 2 cm off the map.
    above = top_down_pose(GRASP + [0.0, 0.0, turn.height], YAW)
    start, end = robot.solve_ik(above, near), robot.solve_ik(above, turn.joints)
    whole_arm = link_clearances(box, ALL_SPHERES)
    assert turn.height >= 0.12
    assert all(np.all(whole_arm(start + f * (end - start)) >= ARM_CLEARANCE) for f in np.linspace(0, 1, 25))


def test_no_turn_where_the_nearest_configuration_clears_or_the_other_does_not(world: object) -> None:
    robot = world.robot  # type: ignore[attr-defined]
    near, _ = _box_under_the_wrist(robot)
    assert wrist_turn(robot, voxel_cube(np.array([-0.3, -0.5, 0.05])), GRASP, YAW, lowest=0.12) is None
    both_sides = voxel_cube(GRASP + [0.0, 0.0, 0.2], half=0.2)  # a block round the whole wrist's reach
    assert wrist_turn(robot, both_sides, GRASP, YAW, lowest=0.12) is None


def test_the_grasp_check_reaches_a_grasp_under_the_box_edge_only_with_the_other_wrist(world: object) -> None:
    robot = world.robot  # type: ignore[attr-defined]
    _, box = _box_under_the_wrist(robot)
    pose = top_down_pose(GRASP, YAW)
    assert not arm_reaches(robot, box, wrist=True)(pose)
    assert arm_reaches(robot, box, wrist=True, other_wrist=True)(pose)


def test_the_primitive_turns_the_wrist_above_the_grasp_and_descends_in_the_other_configuration(world: object) -> None:
    robot = world.robot  # type: ignore[attr-defined]
    near, box = _box_under_the_wrist(robot)
    primitive = GraspPrimitive(robot, GRASP, YAW, world.control_period, wrist_turn=partial(wrist_turn, robot, box))  # type: ignore[attr-defined]
    assert primitive.turn is not None
    phases, joints_at_close = [], None
    while primitive.tick():
        if not phases or phases[-1] != primitive.phase:
            phases.append(primitive.phase)
        if primitive.phase == "close" and joints_at_close is None:
            joints_at_close = robot.joint_positions()
        world.step()  # type: ignore[attr-defined]
    assert phases[:5] == ["open", "rise", "approach", "turn", "descend"]
    assert joints_at_close is not None
    assert math.sin(joints_at_close[4]) * math.sin(near[4]) < 0, "grasped in the other wrist configuration"
    np.testing.assert_allclose(tool_pose(joints_at_close, robot.base_pose)[:3, 3], GRASP, atol=0.01)
    assert primitive.outcome is not None and primitive.outcome.failure == "nothing_held"  # an empty table

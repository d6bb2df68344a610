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
from rfgrasp_bt.motion import GraspPrimitive, joint_step, top_down_pose
from rfgrasp_bt.motion.links import ALL_SPHERES, ARM_CLEARANCE, joint_move_clear, link_clearances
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


def test_the_grasp_descends_on_the_branch_its_check_solved_whatever_the_arm_did_since(world: object) -> None:
    """Stress single_target seed 417: the decision's check cleared one IK branch, the primitive's own IK (from where
    the arm stood after its rise) landed on another, base turned 2.3 rad and elbow over, whose wrist hit a box."""
    robot = world.robot  # type: ignore[attr-defined]
    grasp = np.array([0.069, -0.269, 0.023])
    primitive = GraspPrimitive(robot, grasp, YAW, world.control_period)  # type: ignore[attr-defined]
    pose = top_down_pose(grasp, primitive.yaw)
    checked = robot.solve_ik(pose)  # as arm_reaches solves it: from where the arm stands at the decision
    elsewhere = robot.solve_ik(pose, seed=np.array([-3.72, -2.27, -2.15, -3.44, -1.57, -1.95]))
    assert checked is not None and elsewhere is not None
    robot.reset_joints(elsewhere)  # the arm moved on: IK from here keeps to the other branch
    assert joint_step(robot.solve_ik(pose), checked) > 2.0
    joints_at_close = None
    while primitive.tick():
        if primitive.phase == "close" and joints_at_close is None:
            joints_at_close = robot.joint_positions()
        world.step()  # type: ignore[attr-defined]
    assert joints_at_close is not None
    assert joint_step(joints_at_close, checked) < 0.01, "closed on the branch the check cleared"


def test_a_joint_move_is_clear_only_where_no_link_sweeps_through_the_map(world: object) -> None:
    """A joint move's links sweep where no straight tool leg goes: checked along the joint line itself."""
    robot = world.robot  # type: ignore[attr-defined]
    start = robot.joint_positions()
    goal = start + np.array([1.2, 0.0, 0.0, 0.0, 0.0, 0.0])  # the base turns: the arm swings round
    halfway = start + 0.5 * (goal - start)
    forearm = sphere_centres(
        halfway, WORKSPACE.base_pose(), spheres=tuple(s for s in arm_spheres() if s.name.startswith("forearm"))
    )
    assert not joint_move_clear(robot, voxel_cube(forearm[len(forearm) // 2]), goal)
    assert joint_move_clear(robot, voxel_cube(np.array([0.3, 0.5, -0.2])), goal)
    assert joint_move_clear(robot, voxel_cube(forearm[len(forearm) // 2]), start - (goal - start)), "swinging away"


def test_the_turn_is_checked_between_a_dozen_samples(world: object) -> None:
    """Stress soft_cover seed 1007: the wrist joints turn about 3 rad, and the spheres came within 1.6 cm of a box
    between a dozen evenly spaced samples of the turn that cleared it by 2 cm. A map point beside the fingertips
    halfway between the first two such samples, which all of them clear, moves the turn elsewhere."""
    robot = world.robot  # type: ignore[attr-defined]
    near, box = _box_under_the_wrist(robot)
    first = wrist_turn(robot, box, GRASP, YAW, lowest=0.12)
    assert first is not None
    above = top_down_pose(GRASP + [0.0, 0.0, first.height], YAW)
    start, end = robot.solve_ik(above, near), robot.solve_ik(above, first.joints)
    dozen = [start + f * (end - start) for f in np.linspace(0.0, 1.0, 13)]
    tips = next(s for s in arm_spheres() if s.name == "fingertips")
    centre = sphere_centres(start + (end - start) / 24, WORKSPACE.base_pose(), spheres=(tips,))[0]

    def with_point(point: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        return lambda query: np.minimum(box(query), np.linalg.norm(np.atleast_2d(query) - point, axis=1))

    beside = (centre + (tips.radius + 0.012) * np.array(d) for d in np.vstack([np.eye(3), -np.eye(3)]))
    point = next(
        p for p in beside if all(np.all(link_clearances(with_point(p), ALL_SPHERES)(q) >= ARM_CLEARANCE) for q in dozen)
    )
    turn = wrist_turn(robot, with_point(point), GRASP, YAW, lowest=0.12)
    assert turn is None or turn.height > first.height
    if turn is not None:
        above = top_down_pose(GRASP + [0.0, 0.0, turn.height], YAW)
        start, end = robot.solve_ik(above, near), robot.solve_ik(above, turn.joints)
        whole_arm = link_clearances(with_point(point), ALL_SPHERES)
        along = (start + f * (end - start) for f in np.linspace(0.0, 1.0, 201))
        assert all(np.all(whole_arm(q) >= ARM_CLEARANCE - 0.003) for q in along)


def test_a_turn_held_by_something_the_map_missed_stops_there(world: object) -> None:
    """Stress soft_cover seed 1007: a finger met a box's side the map put 2 cm off, and the turn pressed on for 80
    ticks until its phase's timeout. A block the map does not show, in the turn's way, stops it within half a
    second of the wrist's creep, short of the grasp (``approach_blocked``)."""
    import pybullet as p

    from rfgrasp_bt.motion.grasp import PHASE_TIMEOUTS, STALL_SECONDS

    robot = world.robot  # type: ignore[attr-defined]
    _, box = _box_under_the_wrist(robot)
    primitive = GraspPrimitive(robot, GRASP, YAW, world.control_period, wrist_turn=partial(wrist_turn, robot, box))  # type: ignore[attr-defined]
    while primitive.tick() and primitive.phase != "turn":
        world.step()  # type: ignore[attr-defined]
    assert primitive.phase == "turn"
    primitive.tick()  # commands the turn
    start, goal = robot.joint_positions(), primitive._turn_goal
    assert goal is not None
    tips = next(s for s in arm_spheres() if s.name == "fingertips")
    in_the_way = sphere_centres(start + 0.4 * (goal - start), WORKSPACE.base_pose(), spheres=(tips,))[0]
    client = world.client  # type: ignore[attr-defined]
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.03, 0.03, 0.03], physicsClientId=client)
    p.createMultiBody(0.0, shape, basePosition=in_the_way.tolist(), physicsClientId=client)
    turn_ticks = 0
    while primitive.phase == "turn" and primitive.tick():
        turn_ticks += 1
        world.step()  # type: ignore[attr-defined]
    assert primitive.outcome is not None and primitive.outcome.failure == "approach_blocked"
    assert joint_step(robot.joint_positions(), goal) > 0.5, "held well short of the turn's end"
    timeout_ticks = round(PHASE_TIMEOUTS["turn"] / world.control_period)  # type: ignore[attr-defined]
    assert turn_ticks < timeout_ticks / 2, f"pressed on for {turn_ticks} ticks ({STALL_SECONDS} s of creep stops it)"

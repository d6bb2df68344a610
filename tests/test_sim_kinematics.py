"""The generated URDF, the numeric FK and the closed-form IK agree, across the whole table."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.ik import flange_ik_solutions, solve_ik
from rfgrasp_bt.kinematics import UR5E, link_frames, tool_pose
from rfgrasp_bt.motion import top_down_pose
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.sim.bodies import PEDESTAL_RADIUS

EMPTY = {"name": "empty"}


@pytest.fixture(scope="module")
def world():
    w = load_world(EMPTY, seed=0)
    yield w
    w.close()


def _link_pose(world, name: str) -> np.ndarray:
    st = p.getLinkState(
        world.robot.body_id, world.robot.link_index[name], computeForwardKinematics=True, physicsClientId=world.client
    )
    T = np.eye(4)
    T[:3, :3] = np.array(p.getMatrixFromQuaternion(st[5])).reshape(3, 3)
    T[:3, 3] = st[4]
    return T


def test_urdf_link_poses_equal_numeric_fk_over_random_joints(world):
    rng = np.random.default_rng(7)
    arm_joints = world.robot._arm_joints
    worst_position, worst_rotation = 0.0, 0.0
    for _ in range(100):
        q = rng.uniform(UR5E.lower_limits, UR5E.upper_limits)
        for j, angle in zip(arm_joints, q, strict=True):
            p.resetJointState(world.robot.body_id, j, angle, physicsClientId=world.client)
        frames = link_frames(q, WORKSPACE.base_pose())
        for i in range(1, 7):
            T = _link_pose(world, "flange" if i == 6 else f"dh_frame_{i}")
            worst_position = max(worst_position, float(np.linalg.norm(T[:3, 3] - frames[i][:3, 3])))
            worst_rotation = max(worst_rotation, float(np.abs(T[:3, :3] - frames[i][:3, :3]).max()))
        tcp = _link_pose(world, "tcp")
        assert np.linalg.norm(tcp[:3, 3] - tool_pose(q, WORKSPACE.base_pose())[:3, 3]) < 1e-3
    assert worst_position < 1e-3
    assert worst_rotation < 1e-3


def test_closed_form_ik_returns_every_branch_exactly():
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 6)
        T = link_frames(q)[-1]
        solutions = flange_ik_solutions(T)
        assert solutions, q
        for s in solutions:
            assert np.abs(link_frames(s)[-1] - T).max() < 1e-6
        assert min(np.abs(np.angle(np.exp(1j * (s - q)))).max() for s in solutions) < 1e-5


def test_ik_answers_the_nearest_valid_branch():
    """solve_ik checks branches nearest the seed first and stops at the first valid one: its answer must
    be the valid branch of least weighted distance, as checking every branch finds it."""
    rng = np.random.default_rng(11)
    base, tool, weights = np.eye(4), UR5E.flange_to_tool, np.array([2.0, 2.0, 1.5, 1.0, 1.0, 0.5])

    def valid(q: np.ndarray, pose: np.ndarray) -> bool:
        frames = link_frames(q, base, UR5E)
        return (
            np.allclose(tool_pose(q, base, UR5E), pose, atol=1e-5)
            and bool(np.all(q >= UR5E.lower_limits) and np.all(q <= UR5E.upper_limits))
            and min(frames[2][2, 3], frames[3][2, 3]) >= 0.0
        )

    compared = 0
    for trial in range(300):
        q = rng.uniform(UR5E.lower_limits, UR5E.upper_limits)
        pose = tool_pose(q, base, UR5E)
        seed = q + rng.normal(0.0, 0.5 if trial % 2 else 0.02, 6)
        costs = []
        for branch in flange_ik_solutions(pose @ np.linalg.inv(tool), UR5E, float(seed[5])):
            turns = np.array([[b + 2 * np.pi * k for k in range(-2, 3)] for b in branch])
            inside = (turns >= UR5E.lower_limits[:, None]) & (turns <= UR5E.upper_limits[:, None])
            if not inside.any(axis=1).all():
                continue
            near = turns[np.arange(6), np.argmin(np.where(inside, np.abs(turns - seed[:, None]), np.inf), axis=1)]
            if valid(near, pose):
                costs.append(float(np.sum(weights * np.abs(near - seed))))
        answer = solve_ik(pose, seed, base, tool, UR5E, min_elbow_height=0.0)
        if not costs:
            continue
        compared += 1
        assert answer is not None
        assert float(np.sum(weights * np.abs(answer - seed))) == pytest.approx(min(costs), abs=1e-6)
    assert compared > 100


def test_ik_reaches_top_down_poses_across_the_whole_table(world):
    base_xy = np.array(WORKSPACE.robot_base[:2])
    misses = []
    count = 0
    for x in np.linspace(WORKSPACE.x_range[0] + 0.03, WORKSPACE.x_range[1] - 0.03, 9):
        for y in np.linspace(WORKSPACE.y_range[0] + 0.03, WORKSPACE.y_range[1] - 0.03, 13):
            if np.linalg.norm(np.array([x, y]) - base_xy) < PEDESTAL_RADIUS + 0.05:
                continue  # the pedestal stands there
            for z in (0.02, 0.15, 0.30):
                for angle in (0.0, np.pi / 2):
                    count += 1
                    pose = top_down_pose(np.array([x, y, z]), angle)
                    q = world.robot.solve_ik(pose)
                    if q is None:
                        misses.append((x, y, z, angle))
                        continue
                    assert np.all(q >= UR5E.lower_limits) and np.all(q <= UR5E.upper_limits)
                    assert np.linalg.norm(tool_pose(q, WORKSPACE.base_pose())[:3, 3] - pose[:3, 3]) < 1e-4
    assert not misses, f"{len(misses)} of {count} poses unreachable, e.g. {misses[:5]}"


def test_commanded_tool_poses_are_reached_by_the_dynamic_arm():
    with load_world(EMPTY, seed=0) as w:
        for xyz in [(0.35, 0.5, 0.05), (0.35, -0.5, 0.05), (-0.35, 0.5, 0.1), (-0.3, -0.45, 0.05), (0.1, 0.0, 0.3)]:
            pose = top_down_pose(np.array(xyz), 0.3)
            assert w.robot.command_tool_pose(pose)
            assert w.run_until_motion_done(timeout=15.0)
            error = np.linalg.norm(w.robot.tool_pose()[:3, 3] - pose[:3, 3])
            assert error < 2e-3, (xyz, error)

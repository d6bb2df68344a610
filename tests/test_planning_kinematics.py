"""The planner's symbolic FK and its DLS IK agree with the numeric DH kinematics the sim is built from."""

from __future__ import annotations

import numpy as np

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.ik import solve_pose_ik
from rfgrasp_bt.kinematics import UR5E, camera_pose, link_frames, tool_pose
from rfgrasp_bt.planning import SymbolicArm

HOME = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])


def test_symbolic_fk_equals_numeric_fk() -> None:
    arm = SymbolicArm()
    base = WORKSPACE.base_pose()
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(UR5E.lower_limits, UR5E.upper_limits)
        np.testing.assert_allclose(np.array(arm.camera_pose(q)), camera_pose(q, base), atol=1e-12)
        np.testing.assert_allclose(np.array(arm.tool_pose(q)), tool_pose(q, base), atol=1e-12)
        frames = link_frames(q, base)
        centres = np.array(arm.sphere_centres(q))
        for k, sphere in enumerate(arm.spheres):
            expected = frames[sphere.frame] @ np.array([*sphere.offset, 1.0])
            np.testing.assert_allclose(centres[:, k], expected[:3], atol=1e-12)


def test_camera_and_fingertip_spheres_sit_on_the_mounts() -> None:
    arm = SymbolicArm()
    names = {s.name: k for k, s in enumerate(arm.spheres)}
    centres = np.array(arm.sphere_centres(HOME))
    np.testing.assert_allclose(centres[:, names["camera"]], camera_pose(HOME, arm.base)[:3, 3], atol=1e-12)
    tip = tool_pose(HOME, arm.base)[:3, 3]
    assert np.linalg.norm(centres[:, names["fingertips"]] - tip) < 0.02


def test_dls_ik_reaches_reachable_camera_poses() -> None:
    base = WORKSPACE.base_pose()
    rng = np.random.default_rng(1)
    for _ in range(10):
        q_goal = HOME + rng.normal(0.0, 0.3, 6)
        target = camera_pose(q_goal, base)
        q, residual = solve_pose_ik(target, HOME)
        assert residual < 1e-3
        reached = camera_pose(q, base)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-3
        assert np.all(q >= UR5E.lower_limits) and np.all(q <= UR5E.upper_limits)

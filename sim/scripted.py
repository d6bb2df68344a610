"""A scripted top-down pick that reads ground truth: for tests and benchmarks of the simulator only.

It checks that the arm, the IK, the Cartesian motions and the gripper can pick each block type. It
is not a skill (skills never read ground truth) and not a grasp planner.
"""

from __future__ import annotations

import numpy as np

from rfgrasp_bt.motion import top_down_pose

from .world import SimWorld

__all__ = ["scripted_pick"]


def scripted_pick(
    world: SimWorld, name: str, closing_angle: float, lift: float = 0.15, approach: float = 0.12, timeout: float = 8.0
) -> bool:
    """Open, go above the object, descend in a straight line, close, lift; True when every motion ran."""
    robot = world.robot
    pose = world.ground_truth.object_pose(name)
    height = world.specs[name].extents[2]
    grasp_z = max(pose[2, 3], 0.012) if height < 0.07 else pose[2, 3] + height / 2 - 0.03
    target = np.array([pose[0, 3], pose[1, 3], grasp_z])
    robot.command_gripper(robot.gripper.stroke)
    if not robot.command_tool_pose(top_down_pose(target + [0, 0, approach], closing_angle)):
        return False
    if not world.run_until_motion_done(timeout):
        return False
    if not robot.command_tool_pose(top_down_pose(target, closing_angle), linear=True):
        return False
    world.run_until_motion_done(timeout)
    robot.command_gripper(0.0)
    world.run_until_motion_done(timeout)
    if not robot.command_tool_pose(top_down_pose(target + [0, 0, lift], closing_angle), linear=True):
        return False
    return world.run_until_motion_done(timeout)

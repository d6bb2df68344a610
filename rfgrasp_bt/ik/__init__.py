"""Inverse kinematics of the UR5e on the DH table of :mod:`rfgrasp_bt.kinematics`, for every part of the project.

- :mod:`.closed_form`: exact, every branch, nearest the seed (:func:`solve_ik`); what a robot moves by.
- :mod:`.numeric`: damped least squares, a best effort that always answers (:func:`solve_pose_ik`);
  the planner's seed uses it where a pose may be out of reach.
- :mod:`.lines`: a straight tool line's joints on the branch it is followed on (:func:`line_joints`): the robot's
  path and every check of one.

Neither imports the simulator: ``rfgrasp_bt.sim`` (pybullet) uses this package, not the other way.
"""

from .closed_form import flange_ik_solutions, pose_error, solve_ik
from .numeric import solve_pose_ik

__all__ = ["flange_ik_solutions", "pose_error", "solve_ik", "solve_pose_ik"]

"""UR5e forward kinematics as casadi expressions, built from the same DH table as the simulator.

The planner differentiates through the camera and gripper poses, so it needs the kinematics as a
symbolic graph; generating it from :data:`rfgrasp_bt.kinematics.UR5E` (and the same base pose and
flange mounts) keeps it identical to the numeric FK the sim and the skills use.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..config import WORKSPACE
from ..kinematics import UR5E, ArmModel, arm_spheres

__all__ = ["symbolic_frames", "SymbolicArm"]


def _dh_sx(theta: ca.SX, d: float, a: float, alpha: float) -> ca.SX:
    ct, st = ca.cos(theta), ca.sin(theta)
    ca_, sa = float(np.cos(alpha)), float(np.sin(alpha))
    return ca.vertcat(
        ca.horzcat(ct, -st * ca_, st * sa, a * ct),
        ca.horzcat(st, ct * ca_, -ct * sa, a * st),
        ca.horzcat(0, sa, ca_, d),
        ca.horzcat(0, 0, 0, 1),
    )


def symbolic_frames(q: ca.SX, base: np.ndarray, arm: ArmModel = UR5E) -> list[ca.SX]:
    """Symbolic world poses of the base and DH frames 1..n (mirrors ``kinematics.link_frames``)."""
    T = ca.SX(ca.DM(base))
    frames = [T]
    for i, joint in enumerate(arm.joints):
        T = ca.mtimes(T, _dh_sx(q[i], joint.d, joint.a, joint.alpha))
        frames.append(T)
    return frames


class SymbolicArm:
    """Camera pose and collision-sphere centres as casadi functions of the joints."""

    def __init__(self, arm: ArmModel = UR5E, base: np.ndarray | None = None) -> None:
        self.arm = arm
        self.base = WORKSPACE.base_pose() if base is None else np.asarray(base, dtype=float)
        q = ca.SX.sym("q", arm.dof)
        frames = symbolic_frames(q, self.base, arm)
        flange = frames[-1]
        camera = ca.mtimes(flange, ca.DM(arm.flange_to_camera))
        tool = ca.mtimes(flange, ca.DM(arm.flange_to_tool))
        self.spheres = arm_spheres(arm)
        centres = [ca.mtimes(frames[s.frame], ca.DM([*s.offset, 1.0]))[:3] for s in self.spheres]
        self.camera_pose = ca.Function("camera_pose", [q], [camera])
        self.tool_pose = ca.Function("tool_pose", [q], [tool])
        self.sphere_centres = ca.Function("sphere_centres", [q], [ca.horzcat(*centres)])
        self.sphere_radii = np.array([s.radius for s in self.spheres])

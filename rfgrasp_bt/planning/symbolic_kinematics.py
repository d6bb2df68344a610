"""UR5e forward kinematics as casadi expressions, built from the same DH table as the simulator.

The planner differentiates through the camera and gripper poses, so it needs the kinematics as a
symbolic graph; generating it from :data:`rfgrasp_bt.kinematics.UR5E` (and the same base pose and
flange mounts) keeps it identical to the numeric FK the sim and the skills use.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..config import WORKSPACE
from ..kinematics import UR5E, ArmModel

__all__ = ["CollisionSphere", "arm_spheres", "symbolic_frames", "SymbolicArm"]


@dataclass(frozen=True)
class CollisionSphere:
    """A sphere rigidly attached to a DH frame (index into ``link_frames``), bounding part of the arm."""

    frame: int
    offset: tuple[float, float, float]
    radius: float
    name: str


def _link_spheres(
    arm: ArmModel, joint: int, name: str, radius: float, fractions: tuple[float, ...]
) -> list[CollisionSphere]:
    """Spheres at ``fractions`` of the straight link from DH frame ``joint`` back to frame ``joint - 1``.

    The sim draws that link as a cylinder between the two frame origins; in frame ``joint``'s
    coordinates the previous origin is ``Rx(-alpha) (-a, 0, -d)``.
    """
    dh = arm.joints[joint - 1]
    c, s = np.cos(dh.alpha), np.sin(dh.alpha)
    back = np.array([-dh.a, dh.d * s, -dh.d * c])
    return [
        CollisionSphere(joint, tuple(float(v) for v in back * f), radius, f"{name}_{k}")
        for k, f in enumerate(fractions)
    ]


def arm_spheres(arm: ArmModel = UR5E) -> tuple[CollisionSphere, ...]:
    """Spheres bounding the arm below the shoulder: upper arm, forearm, wrist, gripper, camera.

    The gripper and camera spheres sit on ``arm.flange_to_tool`` / ``arm.flange_to_camera``; the
    upper arm and forearm get spheres 8-9 cm apart, close enough that with the clearance margin they
    cover the sim's link cylinders. The shoulder stays on its pedestal, above the table, so it is left out.
    """
    n = arm.dof
    tool = arm.flange_to_tool[:3, 3]
    camera = arm.flange_to_camera[:3, 3]
    return (
        *_link_spheres(arm, n - 4, "upper_arm", 0.06, (0.2, 0.4, 0.6, 0.8)),  # the shoulder end stays high
        *_link_spheres(arm, n - 3, "forearm", 0.055, (0.2, 0.4, 0.6, 0.8, 1.0)),  # 1.0: the elbow
        CollisionSphere(n - 3, (0.0, 0.0, 0.0), 0.06, "wrist1"),
        CollisionSphere(n - 2, (0.0, 0.0, 0.0), 0.05, "wrist2"),
        CollisionSphere(n, (0.0, 0.0, 0.0), 0.05, "flange"),
        CollisionSphere(n, tuple(0.55 * tool), 0.055, "gripper_body"),
        CollisionSphere(n, tuple(tool - [0.0, 0.0, 0.01]), 0.045, "fingertips"),
        CollisionSphere(n, tuple(camera), 0.03, "camera"),
    )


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

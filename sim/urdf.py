"""URDF text for the UR5e + 2F-85-like gripper + wrist camera, generated from ``kinematics.UR5E``.

Why generated: the DH table in :mod:`rfgrasp_bt.kinematics` is the single source of truth, so the
simulated arm cannot drift from the FK the planner and the IK use. Standard DH ``Rz(q) Tz(d) Tx(a)
Rx(alpha)`` maps onto URDF as: a revolute joint about z (the ``Rz(q)`` part) followed by a fixed joint
carrying ``Tz(d) Tx(a) Rx(alpha)``. The fixed child links ``dh_frame_<i>`` therefore sit exactly at
``kinematics.link_frames(q)[i]``; ``dh_frame_6`` is the flange. Link geometry is simplified to
cylinders along the DH offsets (``kinematics.link_cylinders``, which the rerun view draws too). The
gripper's two fingers are independent prismatic joints (pybullet ignores ``<mimic>``); the sim drives
both.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from rfgrasp_bt.kinematics import (
    BASE_CYLINDER,
    CAMERA_BODY_BEHIND,
    CAMERA_BODY_SIZE,
    GRIPPER,
    UR5E,
    ArmModel,
    GripperGeometry,
    LinkCylinder,
    link_cylinders,
)

__all__ = ["ARM_JOINT_NAMES", "FINGER_JOINT_NAMES", "GripperGeometry", "GRIPPER", "robot_urdf"]

ARM_JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
_ARM_LINK_NAMES = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link")
_ARM_LINK_MASSES = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)  # UR5e data (kg)
FINGER_JOINT_NAMES = ("left_finger_joint", "right_finger_joint")


def _xyz(v: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF fixed-axis roll-pitch-yaw of a rotation matrix (R = Rz(y) Ry(p) Rx(r))."""
    pitch = math.asin(-float(np.clip(R[2, 0], -1.0, 1.0)))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:
        roll = math.atan2(-R[1, 2], R[1, 1])
        yaw = 0.0
    return roll, pitch, yaw


def _origin(T: np.ndarray) -> str:
    return f'<origin xyz="{_xyz(T[:3, 3])}" rpy="{_xyz(_rpy(T[:3, :3]))}"/>'


def _inertial(mass: float, center: tuple[float, float, float] = (0.0, 0.0, 0.0), size: float = 0.05) -> str:
    i = max(mass * size * size / 6.0, 1e-6)
    return (
        f'<inertial><origin xyz="{_xyz(center)}" rpy="0 0 0"/><mass value="{mass:.6g}"/>'
        f'<inertia ixx="{i:.6g}" ixy="0" ixz="0" iyy="{i:.6g}" iyz="0" izz="{i:.6g}"/></inertial>'
    )


def _shape(kind: str, geometry: str, origin: str, rgba: str) -> str:
    material = f'<material name="{kind}"><color rgba="{rgba}"/></material>'
    visual = f"<visual>{origin}<geometry>{geometry}</geometry>{material}</visual>"
    return visual + f"<collision>{origin}<geometry>{geometry}</geometry></collision>"


def _cylinder(cylinder: LinkCylinder, rgba: str) -> str:
    geometry = f'<cylinder radius="{cylinder.radius}" length="{cylinder.length:.6g}"/>'
    return _shape("link", geometry, _origin(cylinder.pose()), rgba)


def _link(name: str, body: str = "", mass: float = 0.001, center: tuple[float, float, float] = (0, 0, 0)) -> str:
    return f"<link name={quoteattr(name)}>{_inertial(mass, center)}{body}</link>"


def _fixed(name: str, parent: str, child: str, T: np.ndarray) -> str:
    return f'<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>{_origin(T)}</joint>'


def robot_urdf(arm: ArmModel = UR5E, gripper: GripperGeometry = GRIPPER) -> str:
    """The URDF document (base link = DH frame 0)."""
    grey, blue, dark = "0.7 0.7 0.72 1", "0.35 0.55 0.8 1", "0.15 0.15 0.15 1"
    parts = ['<?xml version="1.0"?>', f'<robot name="{arm.name}_2f85">']
    parts.append(_link("base_link", _cylinder(BASE_CYLINDER, grey), 4.0))
    parent = "base_link"
    for i, (joint, cylinders) in enumerate(zip(arm.joints, link_cylinders(arm), strict=True)):
        link = _ARM_LINK_NAMES[i]
        body = "".join(_cylinder(c, blue if c.housing else grey) for c in cylinders)
        corner = np.array([0.0, 0.0, joint.d])
        end = np.array([joint.a, 0.0, joint.d])
        center = tuple(float(c) for c in (corner + end) / 2)
        parts.append(_link(link, body, _ARM_LINK_MASSES[i], center))
        parts.append(
            f'<joint name="{ARM_JOINT_NAMES[i]}" type="revolute"><parent link="{parent}"/><child link="{link}"/>'
            f'<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
            f'<limit lower="{joint.lower:.9g}" upper="{joint.upper:.9g}" effort="{joint.max_effort}" '
            f'velocity="{joint.max_velocity:.9g}"/><dynamics damping="0.0" friction="0.0"/></joint>'
        )
        frame = "flange" if i == arm.dof - 1 else f"dh_frame_{i + 1}"
        ca, sa = math.cos(joint.alpha), math.sin(joint.alpha)
        M = np.array([[1, 0, 0, joint.a], [0, ca, -sa, 0], [0, sa, ca, joint.d], [0, 0, 0, 1.0]])
        parts.append(_link(frame))
        parts.append(_fixed(f"{frame}_fixed", link, frame, M))
        parent = frame

    # Gripper palm on the flange, fingers closing along flange x.
    px, py, pz = gripper.palm_size
    palm_origin = np.eye(4)
    palm_origin[2, 3] = pz / 2
    palm = _shape("palm", f'<box size="{px} {py} {pz}"/>', _origin(palm_origin), dark)
    parts.append(_link("gripper_palm", palm, gripper.mass_palm, (0.0, 0.0, pz / 2)))
    parts.append(_fixed("gripper_palm_fixed", "flange", "gripper_palm", np.eye(4)))
    fx, fy, fz = gripper.finger_size
    half_stroke = gripper.stroke / 2
    for name, sign in zip(FINGER_JOINT_NAMES, (1.0, -1.0), strict=True):
        link = name.replace("_joint", "")
        finger_origin = np.eye(4)
        finger_origin[:3, 3] = (sign * fx / 2, 0.0, fz / 2)
        body = _shape("finger", f'<box size="{fx} {fy} {fz}"/>', _origin(finger_origin), grey)
        parts.append(_link(link, body, gripper.mass_finger, (sign * fx / 2, 0.0, fz / 2)))
        joint_origin = np.eye(4)
        joint_origin[2, 3] = gripper.finger_base_z
        parts.append(
            f'<joint name="{name}" type="prismatic"><parent link="gripper_palm"/><child link="{link}"/>'
            f'{_origin(joint_origin)}<axis xyz="{sign:g} 0 0"/>'
            f'<limit lower="0" upper="{half_stroke:.9g}" effort="{gripper.max_force}" velocity="{gripper.max_speed}"/>'
            "</joint>"
        )
    parts.append(_link("tcp"))
    parts.append(_fixed("tcp_fixed", "flange", "tcp", arm.flange_to_tool))
    # D415-sized housing just behind the optical frame, so it never appears in its own image.
    housing = np.eye(4)
    housing[2, 3] = -CAMERA_BODY_BEHIND
    camera_body = _shape("camera", f'<box size="{_xyz(CAMERA_BODY_SIZE)}"/>', _origin(housing), dark)
    parts.append(_link("camera_optical", camera_body, 0.07, (0.0, 0.0, -CAMERA_BODY_BEHIND)))
    parts.append(_fixed("camera_fixed", "flange", "camera_optical", arm.flange_to_camera))
    parts.append("</robot>")
    return "\n".join(parts)

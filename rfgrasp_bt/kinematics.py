"""UR5e kinematics from its published DH parameters: the one table everything else derives from.

The simulator generates its URDF from :data:`UR5E`, this module computes numeric forward kinematics
from it, and the servoing planner builds its symbolic (casadi) forward kinematics from it too.
Standard (distal) DH convention, as in Universal Robots' published table: each link transform is
``Rz(theta) Tz(d) Tx(a) Rx(alpha)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "DHJoint",
    "ArmModel",
    "UR5E",
    "GripperGeometry",
    "GRIPPER",
    "tips_below_tool",
    "dh_matrix",
    "forward_kinematics",
    "link_frames",
    "tool_pose",
    "camera_pose",
    "LinkCylinder",
    "link_cylinders",
    "CollisionSphere",
    "arm_spheres",
    "base_spheres",
    "sphere_centres",
    "CAMERA_BODY_SIZE",
    "CAMERA_BODY_BEHIND",
]


@dataclass(frozen=True)
class DHJoint:
    d: float
    a: float
    alpha: float
    lower: float
    upper: float
    max_velocity: float  # rad/s
    max_effort: float  # N m


@dataclass(frozen=True)
class ArmModel:
    """A serial arm: DH joints, base pose, and the tool and camera mounts on the flange."""

    name: str
    joints: tuple[DHJoint, ...]
    #: Flange to tool centre point (between the fingertips of a 2F-85-like gripper).
    flange_to_tool: np.ndarray
    #: Flange to the wrist camera's optical frame (OpenCV: z forward, x right, y down).
    flange_to_camera: np.ndarray

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def lower_limits(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper_limits(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])

    @property
    def velocity_limits(self) -> np.ndarray:
        return np.array([j.max_velocity for j in self.joints])


def _translation(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _camera_mount() -> np.ndarray:
    # Camera beside the gripper body, looking along the tool axis; image x along the flange x.
    return _translation(0.0, 0.075, 0.045)


_PI = np.pi
# UR5e data sheet: every joint +-360 deg at 180 deg/s. The elbow is kept to +-180 deg, as in
# Universal Robots' own ROS description, because beyond that the forearm folds through the upper arm.
_VEL = np.deg2rad(180.0)

UR5E = ArmModel(
    name="ur5e",
    joints=(
        DHJoint(d=0.1625, a=0.0, alpha=_PI / 2, lower=-2 * _PI, upper=2 * _PI, max_velocity=_VEL, max_effort=150.0),
        DHJoint(d=0.0, a=-0.425, alpha=0.0, lower=-2 * _PI, upper=2 * _PI, max_velocity=_VEL, max_effort=150.0),
        DHJoint(d=0.0, a=-0.3922, alpha=0.0, lower=-_PI, upper=_PI, max_velocity=_VEL, max_effort=150.0),
        DHJoint(d=0.1333, a=0.0, alpha=_PI / 2, lower=-2 * _PI, upper=2 * _PI, max_velocity=_VEL, max_effort=28.0),
        DHJoint(d=0.0997, a=0.0, alpha=-_PI / 2, lower=-2 * _PI, upper=2 * _PI, max_velocity=_VEL, max_effort=28.0),
        DHJoint(d=0.0996, a=0.0, alpha=0.0, lower=-2 * _PI, upper=2 * _PI, max_velocity=_VEL, max_effort=28.0),
    ),
    flange_to_tool=_translation(0.0, 0.0, 0.150),
    flange_to_camera=_camera_mount(),
)


@dataclass(frozen=True)
class GripperGeometry:
    """A 2F-85-like parallel jaw, in the flange frame (fingers close along flange x).

    The URDF (``rfgrasp_bt.sim.urdf``) is built from it, and the grasp checks of the skills read it.
    """

    stroke: float = 0.085
    palm_size: tuple[float, float, float] = (0.11, 0.05, 0.09)
    finger_size: tuple[float, float, float] = (0.01, 0.022, 0.07)  # thickness (x), width (y), length (z)
    max_force: float = 60.0  # N per finger
    max_speed: float = 0.15  # m/s per finger
    mass_palm: float = 0.8
    mass_finger: float = 0.05

    @property
    def finger_base_z(self) -> float:
        return self.palm_size[2]

    @property
    def tip_z(self) -> float:
        return self.palm_size[2] + self.finger_size[2]


GRIPPER = GripperGeometry()


def tips_below_tool(gripper: GripperGeometry = GRIPPER, arm: ArmModel = UR5E) -> float:
    """How far (m) the fingertips reach below the tool point: a grasp's height names the tool point, what the
    fingers come down on meets their tips."""
    return gripper.tip_z - float(arm.flange_to_tool[2, 3])


def dh_matrix(theta: float, joint: DHJoint) -> np.ndarray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` for one joint."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(joint.alpha), np.sin(joint.alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, joint.a * ct],
            [st, ct * ca, -ct * sa, joint.a * st],
            [0.0, sa, ca, joint.d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def link_frames(q: np.ndarray, base: np.ndarray | None = None, arm: ArmModel = UR5E) -> list[np.ndarray]:
    """World poses of the base and of each DH frame 1..n (the last one is the flange)."""
    T = np.eye(4) if base is None else np.asarray(base, dtype=float).copy()
    frames = [T.copy()]
    for theta, joint in zip(np.asarray(q, dtype=float), arm.joints, strict=True):
        T = T @ dh_matrix(theta, joint)
        frames.append(T.copy())
    return frames


def forward_kinematics(q: np.ndarray, base: np.ndarray | None = None, arm: ArmModel = UR5E) -> np.ndarray:
    """World pose of the flange."""
    return link_frames(q, base, arm)[-1]


def tool_pose(q: np.ndarray, base: np.ndarray | None = None, arm: ArmModel = UR5E) -> np.ndarray:
    """World pose of the tool centre point."""
    return forward_kinematics(q, base, arm) @ arm.flange_to_tool


def camera_pose(q: np.ndarray, base: np.ndarray | None = None, arm: ArmModel = UR5E) -> np.ndarray:
    """World pose of the wrist camera's optical frame."""
    return forward_kinematics(q, base, arm) @ arm.flange_to_camera


@dataclass(frozen=True)
class LinkCylinder:
    """One cylinder of an arm link's simplified shape, between two points of the link's own frame."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float
    housing: bool  # the joint housing (drawn in the arm's accent colour) rather than a tube

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.subtract(self.end, self.start)))

    def pose(self) -> np.ndarray:
        """The cylinder's frame in the link frame: z along its axis, origin at its centre."""
        start, end = np.array(self.start, dtype=float), np.array(self.end, dtype=float)
        z = (end - start) / self.length
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = np.cross(helper, z)
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = (start + end) / 2
        return T


_ARM_LINK_RADII = (0.06, 0.055, 0.045, 0.04, 0.04, 0.035)
#: the wrist camera's D415-sized housing (m) and how far its centre sits behind the optical frame
CAMERA_BODY_SIZE = (0.099, 0.023, 0.02)
CAMERA_BODY_BEHIND = 0.0125
#: the base plate, in DH frame 0
BASE_CYLINDER = LinkCylinder((0.0, 0.0, 0.0), (0.0, 0.0, 0.06), 0.075, housing=False)


def link_cylinders(arm: ArmModel = UR5E) -> list[list[LinkCylinder]]:
    """The shape of each arm link (the URDF's and the viewer's): a housing round the joint, tubes along d and a.

    Link ``i``'s frame is DH frame ``i`` turned by ``q_i`` about its z axis (the URDF's revolute joint);
    the tubes follow the DH offsets to the next frame. A collision proxy, not the real castings.
    """
    shapes = []
    for i, joint in enumerate(arm.joints):
        radius = _ARM_LINK_RADII[i]
        housing_half = radius * 1.1
        # The shoulder housing sits on the base instead of reaching down into the pedestal.
        housing_low = 0.065 if i == 0 else -housing_half
        link = [LinkCylinder((0.0, 0.0, housing_low), (0.0, 0.0, housing_half), radius, housing=True)]
        corner = (0.0, 0.0, joint.d)
        if abs(joint.d) > 1e-6:
            link.append(LinkCylinder((0.0, 0.0, max(housing_low, 0.0)), corner, radius * 0.85, housing=False))
        if abs(joint.a) > 1e-6:
            link.append(LinkCylinder(corner, (joint.a, 0.0, joint.d), radius * 0.85, housing=False))
        shapes.append(link)
    return shapes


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


def base_spheres(arm: ArmModel = UR5E) -> tuple[CollisionSphere, ...]:
    """Spheres bounding what :func:`arm_spheres` leaves out: the base plate and the shoulder link's column (DH frame
    0; they turn only about their own axis) and the shoulder joint's housing (DH frame 1), as
    :data:`BASE_CYLINDER` and :func:`link_cylinders` shape them.

    No motion moves them into anything, so no clearance check needs them; the self-filter does: from a view back over
    the base the wrist camera sees the shoulder, and fused it stands in the map as an obstacle next to the upper
    arm (stress multi_pile seed 468: every route to a view of a tag behind the base met it).
    """
    shoulder, upper_arm = link_cylinders(arm)[:2]
    column, housing = shoulder[-1], upper_arm[0]
    plate_half = BASE_CYLINDER.length / 2
    column_half = column.length / 2
    housing_half = housing.length / 2
    return (
        CollisionSphere(0, (0.0, 0.0, plate_half), float(np.hypot(BASE_CYLINDER.radius, plate_half)), "base"),
        CollisionSphere(
            0, (0.0, 0.0, column.start[2] + column_half), float(np.hypot(column.radius, column_half)), "shoulder_column"
        ),
        CollisionSphere(1, (0.0, 0.0, 0.0), float(np.hypot(housing.radius, housing_half)), "shoulder_housing"),
    )


def sphere_centres(
    q: np.ndarray,
    base: np.ndarray | None = None,
    arm: ArmModel = UR5E,
    spheres: tuple[CollisionSphere, ...] | None = None,
) -> np.ndarray:
    """World centres (N, 3) of ``spheres`` (None: :func:`arm_spheres`) with the arm at ``q``."""
    frames = link_frames(q, base, arm)
    chosen = arm_spheres(arm) if spheres is None else spheres
    return np.array([(frames[s.frame] @ np.array([*s.offset, 1.0]))[:3] for s in chosen])

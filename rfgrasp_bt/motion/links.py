"""The arm's links against the fused map: how far each collision sphere stands from what the map shows.

The tool end has its own checks (the grasp's palm, fingers and camera; the servo's planned boxes); the upper arm,
forearm and wrist reach places the tool never goes: over a tall divider on the way to a grasp, or across a box
on a route the servo takes outside its planner. These queries use the planner's collision spheres
(:func:`~rfgrasp_bt.kinematics.arm_spheres`) and a map's ``obstacle_distance``, so every motion checks its links
the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence

import numpy as np

from ..config import WORKSPACE
from ..ik.lines import line_joints, pose_interpolation
from ..interfaces import CameraFrame, Robot
from ..kinematics import UR5E, ArmModel, arm_spheres, base_spheres, sphere_centres, tool_pose

__all__ = [
    "ARM_CLEARANCE",
    "WAY_SAMPLES",
    "LINKS",
    "ALL_SPHERES",
    "SELF_FILTER_MARGIN",
    "link_clearances",
    "own_body",
    "without_arm",
    "way_clear",
    "way_samples",
    "joint_move_samples",
    "joint_move_clear",
]

#: On a way across, the arm's links keep this far (m) from what the map shows.
ARM_CLEARANCE = 0.02
#: Tool poses checked along each straight leg of a way.
WAY_SAMPLES = 8
#: A joint move is checked at least every this much (rad) of its largest joint turn.
JOINT_MOVE_STEP = 0.05
#: The collision spheres (names' prefixes) a way across checks: the links above the tool end.
LINKS = ("upper_arm", "forearm", "wrist")
#: Every collision sphere of the arm: the links, the flange, the gripper, its fingertips and the camera.
ALL_SPHERES = ("",)
#: How much (m) the spheres grow to mask the arm out of its own camera's frames: they bound the links within a
#: centimetre or two, and depth noise spreads a link's surface.
SELF_FILTER_MARGIN = 0.02


def own_body(robot: Robot, arm: ArmModel = UR5E, margin: float = SELF_FILTER_MARGIN) -> np.ndarray:
    """The arm where it stands as spheres (S, 4: world centre, radius), to mask it out of a frame with
    :func:`~rfgrasp_bt.perception.heightmap.without_spheres` (:func:`without_arm`).

    The wrist camera sees the arm's own forearm and fingers (from an elbow-low start, from a look-down); fused,
    they become obstacles that cast occluded regions, and a pinch search takes a link in view for the highest
    thing to grasp (stress soft_cover seed 181: three cover grasps at 30-41 cm, on the forearm). The base and the
    shoulder (:func:`~rfgrasp_bt.kinematics.base_spheres`) are masked too: a view back over the base sees them.
    """
    spheres = (*arm_spheres(arm), *base_spheres(arm))
    centres = sphere_centres(robot.joint_positions(), WORKSPACE.base_pose(), arm, spheres)
    radii = np.array([s.radius + margin for s in spheres])
    return np.column_stack([centres, radii])


def without_arm(frame: CameraFrame, robot: Robot) -> CameraFrame:
    """``frame`` with no return on the arm where it stands (:func:`own_body`): what skills and the grasp training
    fuse and search."""
    from ..perception.heightmap import without_spheres

    return without_spheres(frame, own_body(robot))


def link_clearances(
    obstacle_distance: Callable[[np.ndarray], np.ndarray], prefixes: tuple[str, ...] = LINKS, arm: ArmModel = UR5E
) -> Callable[[np.ndarray], np.ndarray]:
    """Joints -> the distance (m) from each collision sphere named with one of ``prefixes`` to the map, less its
    radius (at the project's base pose)."""
    spheres = tuple(s for s in arm_spheres(arm) if s.name.startswith(prefixes))
    radii = np.array([s.radius for s in spheres])
    base = WORKSPACE.base_pose()
    return lambda q: obstacle_distance(sphere_centres(q, base, arm, spheres)) - radii


def joint_move_samples(q_from: np.ndarray, q_to: np.ndarray) -> list[np.ndarray]:
    """The joints a joint move from ``q_from`` to ``q_to`` passes (a straight line in joint space), at least
    :data:`WAY_SAMPLES` and at most :data:`JOINT_MOVE_STEP` of the largest joint turn apart, ``q_to`` last."""
    start, goal = np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float)
    samples = max(WAY_SAMPLES, int(np.ceil(np.max(np.abs(goal - start)) / JOINT_MOVE_STEP)))
    return [start + f * (goal - start) for f in np.linspace(0.0, 1.0, samples + 1)[1:]]


def way_samples(
    robot: Robot, corners: Sequence[np.ndarray], arm: ArmModel = UR5E
) -> Iterator[tuple[int, np.ndarray | None, np.ndarray]]:
    """(leg index, tool pose, joints) along the motions that take the tool from where it is through ``corners`` as
    :func:`~rfgrasp_bt.motion.move_straight_or_joint` does: :data:`WAY_SAMPLES` poses of each straight leg on the IK
    branch the arm follows there (:func:`~rfgrasp_bt.ik.lines.line_joints`); where a leg has no straight line, the
    joint move to its end (IK nearest the leg's start), every :data:`JOINT_MOVE_STEP` of its largest joint turn, with
    pose None (its tool poses are no line to command). A leg whose end has no IK at all is left out, legs of zero
    length too."""
    q = robot.joint_positions()
    leg_start = robot.tool_pose()
    for leg, leg_end in enumerate(corners):
        leg_end = np.asarray(leg_end, dtype=float)
        if np.allclose(leg_end[:3, 3], leg_start[:3, 3]):
            continue  # no leg (a rise of zero length)
        line = line_joints(robot.solve_ik, leg_start, leg_end, q, WAY_SAMPLES)
        if line is not None:
            for k, q in enumerate(line, 1):
                yield leg, pose_interpolation(leg_start, leg_end, k / WAY_SAMPLES), q
        elif (goal := robot.solve_ik(leg_end, seed=q)) is not None:
            joint_move = joint_move_samples(q, goal)
            for sample in joint_move:
                yield leg, None, sample
            q = joint_move[-1]
        leg_start = leg_end if line is not None else tool_pose(q, WORKSPACE.base_pose(), arm)


def way_clear(
    robot: Robot,
    obstacle_distance: Callable[[np.ndarray], np.ndarray],
    corners: Sequence[np.ndarray],
    arm: ArmModel = UR5E,
    prefixes: tuple[str, ...] = LINKS,
    joints_allowed: Callable[[np.ndarray], bool] | None = None,
) -> bool:
    """Whether straight tool legs from where the tool is through the poses ``corners`` keep the collision spheres
    named with one of ``prefixes`` (the links above the tool end; ``ALL_SPHERES`` for the whole arm)
    :data:`ARM_CLEARANCE` from the map (at the joints :func:`way_samples` follows: the straight lines' branch, the
    joint move where a leg has no line), and those joints pass ``joints_allowed`` where given.

    A link already closer than that where the arm stands may come at most 5 mm closer: it is leaving, or the
    way could never start.
    """
    clearances = link_clearances(obstacle_distance, prefixes, arm)
    needed = np.minimum(ARM_CLEARANCE, clearances(robot.joint_positions()) - 0.005)
    for _, _, q in way_samples(robot, corners, arm):
        if np.any(clearances(q) < needed) or (joints_allowed is not None and not joints_allowed(q)):
            return False
    return True


def joint_move_clear(
    robot: Robot,
    obstacle_distance: Callable[[np.ndarray], np.ndarray],
    q_to: np.ndarray,
    q_from: np.ndarray | None = None,
    arm: ArmModel = UR5E,
    prefixes: tuple[str, ...] = ALL_SPHERES,
) -> bool:
    """Whether a joint-space move from ``q_from`` (where the arm stands) to ``q_to`` keeps the collision spheres
    :data:`ARM_CLEARANCE` from the map, checked every :data:`JOINT_MOVE_STEP` of the largest joint turn: a joint
    move's links sweep where no straight tool leg goes (stress multi_pile seed 411: a look down's forearm through
    a divider). A sphere closer than that at the start may come at most 5 mm closer, as in :func:`way_clear`."""
    clearances = link_clearances(obstacle_distance, prefixes, arm)
    start = robot.joint_positions() if q_from is None else np.asarray(q_from, dtype=float)
    needed = np.minimum(ARM_CLEARANCE, clearances(start) - 0.005)
    return all(np.all(clearances(q) >= needed) for q in joint_move_samples(start, q_to))

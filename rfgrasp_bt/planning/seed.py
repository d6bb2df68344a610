"""The initial trajectory: a straight Cartesian line of the camera toward a viewpoint, through IK.

The paper seeds the optimiser with a straight line from the end-effector to the RFID location
(Sec. IV-B(a)). Driving the camera *onto* the tag would put it inside the clutter and too close to
focus, so the line ends at a viewpoint ``standoff`` metres from the tag, above it and leaning back
toward the robot, with the camera looking at the tag. When an obstacle box stands in that view (a
target hidden behind a box, seen from the robot's side), :func:`clear_viewpoint` leans the other way:
the nearest of a ring of such viewpoints whose line of sight to the tag misses every box. The unbiased
explorer uses the same line toward the centroid of the occluded regions instead (no RF information).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..config import WORKSPACE
from ..ik import solve_pose_ik
from ..kinematics import UR5E, ArmModel, camera_pose
from .obstacles import ObstacleBox

__all__ = [
    "look_at_viewpoint",
    "clear_viewpoint",
    "sight_is_clear",
    "over_the_top",
    "straight_line_seed",
    "limit_steps",
]

#: How far (m) the gripper hangs below the wrist camera: what must clear a box under the camera.
TOOL_DROP = 0.15
#: Bearings (rad) the lean is turned through, in order of preference, when the view toward the robot is blocked.
_LEAN_TURNS = (0.0, np.pi / 4, -np.pi / 4, np.pi / 2, -np.pi / 2, 3 * np.pi / 4, -3 * np.pi / 4, np.pi)


def look_at_viewpoint(
    target: np.ndarray,
    current_camera: np.ndarray,
    standoff: float = 0.30,
    lean: float = 0.35,
    base: np.ndarray | None = None,
    turn: float = 0.0,
) -> np.ndarray:
    """Camera pose ``standoff`` m from ``target`` (above it, leaning toward the robot) looking at it.

    ``turn`` rotates the lean's bearing about the vertical (pi: leaning away from the robot). The roll
    about the viewing axis is the one closest to the current camera's, so the seed does not spin the wrist.
    """
    base = WORKSPACE.base_pose() if base is None else base
    target = np.asarray(target, dtype=float)
    toward_robot = base[:3, 3] - target
    toward_robot[2] = 0.0
    norm = np.linalg.norm(toward_robot)
    toward_robot = toward_robot / norm if norm > 1e-9 else np.zeros(3)
    c, s = np.cos(turn), np.sin(turn)
    toward_robot = np.array([c * toward_robot[0] - s * toward_robot[1], s * toward_robot[0] + c * toward_robot[1], 0.0])
    direction = np.array([0.0, 0.0, 1.0]) + lean * toward_robot
    direction /= np.linalg.norm(direction)
    position = target + standoff * direction
    z = -direction
    x = current_camera[:3, 0] - np.dot(current_camera[:3, 0], z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(current_camera[:3, 1], z)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = position
    return pose


def sight_is_clear(
    camera: np.ndarray, target: np.ndarray, boxes: Sequence[ObstacleBox], clearance: float = 0.05
) -> bool:
    """Whether a camera at ``camera`` (3,), and the tool below it, stay ``clearance`` outside every box and
    the camera sees ``target`` past them.

    Boxes that hold the target (its own object, the pile it lies in) do not count: no viewpoint sees
    past those, and the planner's occluded regions deal with them.
    """
    target = np.asarray(target, dtype=float)
    camera = np.asarray(camera, dtype=float)
    blocking = _blocking(boxes, target)
    if not _clear(camera, blocking, TOOL_DROP, clearance):
        return False
    length = float(np.linalg.norm(target - camera))
    samples = np.linspace(0.0, max(length - 0.06, 0.0) / max(length, 1e-9), 24)
    sight = camera + samples[:, None] * (target - camera)
    return not any(np.min(box.distances(sight)) < 0.0 for box in blocking)


def clear_viewpoint(
    target: np.ndarray,
    current_camera: np.ndarray,
    boxes: Sequence[ObstacleBox],
    standoff: float = 0.30,
    lean: float = 0.35,
    base: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`look_at_viewpoint`, or, when a box blocks it, the nearest turned one that sees the target.

    Without boxes, or when every turn is blocked, the viewpoint leaning toward the robot.
    """
    default = look_at_viewpoint(target, current_camera, standoff, lean, base)
    if not boxes or sight_is_clear(default[:3, 3], target, boxes):
        return default
    clear = [
        pose
        for turn in _LEAN_TURNS[1:]
        for pose in [look_at_viewpoint(target, current_camera, standoff, lean, base, turn)]
        if sight_is_clear(pose[:3, 3], target, boxes)
    ]
    if not clear:
        return default
    return min(clear, key=lambda pose: float(np.linalg.norm(pose[:3, 3] - current_camera[:3, 3])))


def ranked_viewpoints(
    target: np.ndarray,
    current_camera: np.ndarray,
    boxes: Sequence[ObstacleBox],
    standoffs: Sequence[float] = (0.30, 0.40, 0.24),
    leans: Sequence[float] = (0.35, 0.0, 0.8),
    base: np.ndarray | None = None,
) -> list[np.ndarray]:
    """Camera poses looking at ``target`` from every standoff, lean and turn: those that see it past the
    boxes first, then the blocked ones, each group nearest to ``current_camera`` first.

    The caller takes the first one the arm can reach (a single :func:`clear_viewpoint` may have no IK).
    """
    poses = [
        look_at_viewpoint(target, current_camera, standoff, lean, base, turn)
        for standoff in standoffs
        for lean in leans
        for turn in (_LEAN_TURNS if lean > 0 else (0.0,))
    ]
    here = np.asarray(current_camera)[:3, 3]
    return sorted(
        poses,
        key=lambda pose: (not sight_is_clear(pose[:3, 3], target, boxes), float(np.linalg.norm(pose[:3, 3] - here))),
    )


def limit_steps(path: np.ndarray, horizon: int, step_limit: float) -> np.ndarray:
    """(horizon + 1, n) waypoints along a dense joint path, at most ``step_limit`` rad apart per joint.

    The trajectory follows the path as far as the step limit allows in ``horizon`` steps, then holds.
    """
    out = [path[0]]
    current = path[0].copy()
    i = 1
    while len(out) < horizon + 1:
        # Advance along the path to the farthest dense point within the step limit.
        while i < len(path) and np.max(np.abs(path[i] - current)) <= step_limit:
            i += 1
        if i >= len(path):
            current = path[-1].copy()
        elif np.max(np.abs(path[i - 1] - current)) > 1e-12:
            current = path[i - 1].copy()
        else:  # one dense step exceeds the limit: move toward it by the limit
            current = current + np.clip(path[i] - current, -step_limit, step_limit)
        out.append(current.copy())
    return np.array(out)


def straight_line_seed(
    q0: np.ndarray,
    goal: np.ndarray,
    horizon: int,
    step_limit: float,
    base: np.ndarray | None = None,
    arm: ArmModel = UR5E,
    resolution: float = 0.02,
    via: Sequence[np.ndarray] = (),
) -> np.ndarray:
    """(horizon + 1, n) joints moving the camera on a straight line (slerped orientation) toward ``goal``.

    With ``via`` positions the line is a polyline through them (orientation slerped over its length).
    """
    base = WORKSPACE.base_pose() if base is None else base
    start = camera_pose(q0, base, arm)
    corners = np.array([start[:3, 3], *(np.asarray(v, dtype=float) for v in via), goal[:3, 3]])
    legs = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    length = float(legs.sum())
    angle = np.linalg.norm(Rotation.from_matrix(goal[:3, :3] @ start[:3, :3].T).as_rotvec())
    n = max(2, int(np.ceil(max(length / resolution, angle / (resolution * 5)))) + 1)
    fractions = np.linspace(0.0, 1.0, n)[1:]
    rotations = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([start[:3, :3], goal[:3, :3]])))(fractions).as_matrix()
    along = np.concatenate([[0.0], np.cumsum(legs)]) / max(length, 1e-12)
    path = [np.asarray(q0, dtype=float)]
    q = path[0]
    travel = 0.0  # the step-limited trajectory cannot get past this much Chebyshev path length
    for s, rotation in zip(fractions, rotations, strict=True):
        if travel > horizon * step_limit:
            break
        pose = np.eye(4)
        pose[:3, :3] = rotation
        pose[:3, 3] = [np.interp(s, along, corners[:, axis]) for axis in range(3)]
        q, _ = solve_pose_ik(pose, q, mount=arm.flange_to_camera, base=base, arm=arm, iterations=30)
        travel += float(np.max(np.abs(q - path[-1])))
        path.append(q)
    return limit_steps(np.array(path), horizon, step_limit)


def over_the_top(
    start: np.ndarray,
    goal: np.ndarray,
    target: np.ndarray,
    boxes: Sequence[ObstacleBox],
    drop: float = TOOL_DROP,
    margin: float = 0.05,
) -> list[np.ndarray]:
    """Via positions for the seed's camera line from ``start`` to ``goal`` (3,): none when the line is clear.

    A line on which the camera, or the tool hanging ``drop`` below it, comes within ``margin`` of a box
    (other than the target's own) goes up first, across at the height that clears every such box,
    then down to the goal.
    """
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    blocking = _blocking(boxes, target)
    if _clear(start + np.linspace(0.0, 1.0, 24)[:, None] * (goal - start), blocking, drop, margin):
        return []
    top = max(float(box.center[2] + box.half_extents[2]) for box in blocking)
    height = max(float(start[2]), float(goal[2]), top + drop + margin)
    return [np.array([start[0], start[1], height]), np.array([goal[0], goal[1], height])]


def _blocking(boxes: Sequence[ObstacleBox], target: np.ndarray) -> list[ObstacleBox]:
    """The boxes that can stand between a camera and ``target``: not the ones holding it."""
    return [box for box in boxes if box.distance(target) > 0.02]


def _clear(cameras: np.ndarray, boxes: Sequence[ObstacleBox], drop: float, margin: float) -> bool:
    """The camera positions ``cameras`` ((3,) or (N, 3)) and the points down to ``drop`` below each stay
    ``margin`` outside every box."""
    below = np.asarray(cameras, dtype=float).reshape(-1, 1, 3) - np.linspace(0.0, drop, 4)[:, None] * [0.0, 0.0, 1.0]
    points = below.reshape(-1, 3)
    return all(np.min(box.distances(points)) >= margin for box in boxes)

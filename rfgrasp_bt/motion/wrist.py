"""The other wrist configuration of a top-down grasp: the first wrist joint on the far side of the tool's axis.

With the tool pointing down, the UR's first wrist joint stands 10 cm off the tool's axis on the side the arm
reaches from, whatever the jaw yaw (the yaw is the last joint's). Beside a box on that side, as tall as the
wrist above the grasp, every grasp there hangs the wrist over the box's edge (stress prioritized_sorting seed
234: one grasp grazed it and lifted nothing, then every decision was refused). The IK branch of the opposite
wrist-2 sign, shoulder and elbow kept, puts that joint on the far side. The arm turns into it above the grasp
(a joint move in which mostly the wrist turns) at the lowest height where the whole arm keeps
:data:`~rfgrasp_bt.motion.links.ARM_CLEARANCE` from the map all through the turn, then descends in it. The turn is
checked as any joint move is, every :data:`~rfgrasp_bt.motion.links.JOINT_MOVE_STEP` of its largest joint turn: the
wrist joints turn about 3 rad, and at a dozen evenly spaced samples the open fingers moved 7 cm between two (stress
soft_cover seed 1007: the spheres came within 1.6 cm of a box between samples that cleared it by 2, and a finger
pressed on the box's side for 80 ticks).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..interfaces import Robot
from ..kinematics import UR5E, ArmModel
from .links import ALL_SPHERES, ARM_CLEARANCE, LINKS, joint_move_samples, link_clearances
from .poses import top_down_pose

__all__ = ["WRIST_TURN_CEILING", "WristTurn", "other_wrist_seed", "wrist_turn"]

#: Heights (m above the grasp point) the turn is tried at: from the caller's lowest up in WRIST_TURN_STEP steps.
WRIST_TURN_STEP = 0.05
WRIST_TURN_CEILING = 0.45


@dataclass(frozen=True)
class WristTurn:
    """Where a grasp turns into the other wrist configuration."""

    #: Joints at the grasp pose in the other configuration: the seed of every IK solution of the grasp after it.
    joints: np.ndarray
    #: Height (m) above the grasp point at which the arm turns.
    height: float


def other_wrist_seed(q: np.ndarray) -> np.ndarray:
    """Joints near the other wrist configuration of ``q`` (a top-down pose): the first and last wrist joints a
    half turn round, the second mirrored. IK seeded here returns that branch (shoulder and elbow kept)."""
    seed = np.array(q, dtype=float)
    seed[3] += -math.pi if seed[3] > 0 else math.pi
    seed[4] = -seed[4]
    seed[5] += -math.pi if seed[5] > 0 else math.pi
    return seed


def _wrist_side(q: np.ndarray) -> float:
    return math.copysign(1.0, math.sin(float(q[4])))


def wrist_turn(
    robot: Robot,
    obstacle_distance: Callable[[np.ndarray], np.ndarray],
    position: np.ndarray,
    yaw: float,
    lowest: float,
    seed: np.ndarray | None = None,
    arm: ArmModel = UR5E,
    near: np.ndarray | None = None,
) -> WristTurn | None:
    """The turn into the other wrist configuration for a top-down grasp at ``position``, ``yaw``, where the nearest
    configuration (IK from ``seed``, else from where the arm stands; ``near``, where the caller solved it already)
    puts the links above the tool end (:data:`~rfgrasp_bt.motion.links.LINKS`) on the map and the other keeps them
    off it; None otherwise, or where no height from ``lowest`` (m above the grasp) up to
    :data:`WRIST_TURN_CEILING` lets the arm turn clear."""
    links = link_clearances(obstacle_distance, LINKS, arm)
    position = np.asarray(position, dtype=float)
    grasp = top_down_pose(position, yaw)
    if near is None:
        near = robot.solve_ik(grasp, seed)
    if near is None or np.all(links(near) >= 0.0):
        return None
    other = robot.solve_ik(grasp, other_wrist_seed(near))
    if other is None or _wrist_side(other) == _wrist_side(near) or np.any(links(other) < 0.0):
        return None
    whole_arm = link_clearances(obstacle_distance, ALL_SPHERES, arm)
    height = lowest
    while height <= WRIST_TURN_CEILING + 1e-9:
        above = top_down_pose(position + np.array([0.0, 0.0, height]), yaw)
        start, end = robot.solve_ik(above, near), robot.solve_ik(above, other)
        if (
            start is not None
            and end is not None
            and _wrist_side(end) != _wrist_side(start)
            and all(np.all(whole_arm(q) >= ARM_CLEARANCE) for q in (start, *joint_move_samples(start, end)))
        ):
            return WristTurn(other, height)
        height += WRIST_TURN_STEP
    return None

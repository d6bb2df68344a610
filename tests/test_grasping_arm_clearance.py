"""The arm's links on the way to a grasp and at it: the tool's transit height does not look at the forearm."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from voxel_cubes import voxel_cube

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.grasping.clearance import arm_transit_height, links_clear
from rfgrasp_bt.kinematics import arm_spheres, sphere_centres
from rfgrasp_bt.motion import top_down_pose
from rfgrasp_bt.motion.links import ARM_CLEARANCE, way_clear

GRASP = np.array([0.28, 0.40, 0.03])
YAW = 0.3


@pytest.fixture()
def robot() -> Iterator[object]:
    from rfgrasp_bt.sim.world import load_world

    world = load_world({"name": "arm_clearance_test", "targets": [], "objects": []}, seed=0)
    yield world.robot
    world.close()


def _forearm(q: np.ndarray) -> np.ndarray:
    spheres = tuple(s for s in arm_spheres() if s.name.startswith("forearm"))
    return sphere_centres(q, WORKSPACE.base_pose(), spheres=spheres)


def test_a_grasp_whose_forearm_would_stand_in_a_mapped_wall_is_not_clear(robot: object) -> None:
    q = robot.solve_ik(top_down_pose(GRASP, YAW))  # type: ignore[attr-defined]
    assert q is not None
    wall = voxel_cube(_forearm(q)[2])
    assert not links_clear(wall)(q)
    assert links_clear(voxel_cube(np.array([-0.3, -0.5, 0.05])))(q), "a box far from the arm does not count"


def test_a_box_edge_under_the_wrist_counts_only_where_the_wrist_is_checked(robot: object) -> None:
    """Paper M1N1/27: a small item beside a box as tall as the wrist above it; the wrist grazes the box's top."""
    q = robot.solve_ik(top_down_pose(GRASP, YAW))  # type: ignore[attr-defined]
    assert q is not None
    wrist = tuple(s for s in arm_spheres() if s.name == "wrist1")
    centre = sphere_centres(q, WORKSPACE.base_pose(), spheres=wrist)[0]
    box_top = voxel_cube(centre - [0.0, 0.0, 0.08])  # its top 5 cm under the wrist's centre, inside the sphere
    assert links_clear(box_top)(q), "the upper arm and forearm clear it"
    assert not links_clear(box_top, wrist=True)(q)
    lower = voxel_cube(centre - [0.0, 0.0, 0.12])
    assert links_clear(lower, wrist=True)(q), "a box 9 cm under the wrist does not count"


def test_the_way_across_rises_until_the_forearm_clears_a_wall_below_it(robot: object) -> None:
    low = 0.20
    above = top_down_pose(GRASP + [0.0, 0.0, low - GRASP[2]], YAW)
    q_above = robot.solve_ik(above)  # type: ignore[attr-defined]
    assert q_above is not None
    wall_centre = _forearm(q_above)[1]  # where the forearm passes arriving over the grasp at the low height
    wall = voxel_cube(wall_centre)
    start = sphere_centres(robot.joint_positions(), WORKSPACE.base_pose())  # type: ignore[attr-defined]
    assert np.min(wall(start)) > 0.1, "the wall is nowhere near the arm where it stands"

    level = arm_transit_height(robot, wall, GRASP, YAW, low)  # type: ignore[arg-type]
    assert level > low
    q_high = robot.solve_ik(top_down_pose(GRASP + [0.0, 0.0, level - GRASP[2]], YAW), seed=q_above)  # type: ignore[attr-defined]
    spheres = tuple(s for s in arm_spheres() if s.name.startswith("forearm"))
    radii = np.array([s.radius for s in spheres])
    assert np.all(wall(_forearm(q_high)) - radii >= ARM_CLEARANCE)
    nothing = voxel_cube(np.array([-0.3, -0.5, 0.05]))
    assert arm_transit_height(robot, nothing, GRASP, YAW, low) == low  # type: ignore[arg-type]


def test_a_route_whose_forearm_sweeps_through_a_wall_is_not_clear(robot: object) -> None:
    """Paper M5N15/23: the servo's reseed route cleared the mapped boxes with the camera while the forearm
    crossed one. ``way_clear`` follows the route's straight legs with IK and checks the links on each."""
    start = robot.tool_pose()  # type: ignore[attr-defined]
    corner = top_down_pose(np.array([0.28, -0.45, 0.25]), YAW)
    q_mid = robot.solve_ik(top_down_pose(0.5 * (start[:3, 3] + corner[:3, 3]), YAW))  # type: ignore[attr-defined]
    assert q_mid is not None
    standing = sphere_centres(robot.joint_positions(), WORKSPACE.base_pose())  # type: ignore[attr-defined]
    passing = _forearm(q_mid)
    away = passing[np.argmax([np.min(np.linalg.norm(standing - p, axis=1)) for p in passing])]
    wall = voxel_cube(away)  # where the forearm passes halfway along, away from where the arm stands
    assert np.min(wall(standing)) > 0.1
    assert not way_clear(robot, wall, [corner])  # type: ignore[arg-type]
    assert way_clear(robot, voxel_cube(np.array([-0.3, -0.5, 0.05])), [corner])  # type: ignore[arg-type]


def test_a_route_whose_joints_leave_what_is_allowed_is_not_clear(robot: object) -> None:
    """The reseed route also keeps the elbow up: ``joints_allowed`` sees each leg's IK solutions."""
    corner = top_down_pose(np.array([0.28, -0.45, 0.25]), YAW)
    nothing = voxel_cube(np.array([-0.3, -0.5, 0.05]))
    seen: list[np.ndarray] = []

    def elbow_up(q: np.ndarray) -> bool:
        seen.append(q)
        return bool(-np.pi < q[1] < 0.0)

    assert way_clear(robot, nothing, [corner], joints_allowed=elbow_up)  # type: ignore[arg-type]
    assert len(seen) >= 2, "each sample of the leg is asked"
    lowest = min(float(q[1]) for q in seen)
    # A range the route's lowest shoulder lift leaves: not clear, though no link comes near anything.
    assert not way_clear(robot, nothing, [corner], joints_allowed=lambda q: q[1] > lowest + 1e-3)  # type: ignore[arg-type]

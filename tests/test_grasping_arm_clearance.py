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


def test_a_box_top_under_the_wrist_that_only_the_height_map_shows_counts_where_it_is_passed(robot: object) -> None:
    """Stress single_target 1186: the wrist came down on a box top that no frame saw (no voxel within 5 cm); the
    wall map stands the box as high as the free space seen above it."""
    from dataclasses import replace

    from rfgrasp_bt.perception import WorkspaceMap

    q = robot.solve_ik(top_down_pose(GRASP, YAW))  # type: ignore[attr-defined]
    assert q is not None
    wrist = tuple(s for s in arm_spheres() if s.name == "wrist2")
    centre = sphere_centres(q, WORKSPACE.base_pose(), spheres=wrist)[0]
    nothing_near = voxel_cube(np.array([-0.3, -0.5, 0.05]))
    maps = WorkspaceMap().heightmaps()
    box = maps.world_to_pixel(np.array([centre[:2] - 0.02, centre[:2] + 0.02]))
    under = replace(maps, height=np.zeros_like(maps.height))
    under.height[box[0, 0] : box[1, 0], box[0, 1] : box[1, 1]] = centre[2] - 0.03  # inside the 5 cm sphere
    assert links_clear(nothing_near, wrist=True)(q), "the voxels show nothing there"
    assert not links_clear(nothing_near, wrist=True, heightmaps=under)(q)
    lower = replace(under, height=np.where(under.height > 0, centre[2] - 0.06, 0.0).astype(np.float32))
    assert links_clear(nothing_near, wrist=True, heightmaps=lower)(q), "a top 6 cm under it does not count"
    assert links_clear(nothing_near, heightmaps=under)(q), "without the wrist, the height map is not read"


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


#: A straight line past the base's axis (found by a search over such lines): IK chained at eight coarse poses
#: lands on another branch than the robot's own 5 mm chain, which turns the base the other way.
_PAST_THE_BASE = (
    top_down_pose(np.array([-0.254, 0.467, 0.277]), 1.658),
    top_down_pose(np.array([-0.219, -0.444, 0.316]), -1.0),
)
_HOME = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])


def test_a_line_past_the_base_is_checked_on_the_branch_the_robot_follows() -> None:
    """Stress single_target 690, 691: the reseed's route was checked on one IK branch and driven on another, and
    the forearm met a box the check had cleared. ``way_samples`` follows the robot's branch."""
    from rfgrasp_bt.ik.lines import line_joints, pose_interpolation
    from rfgrasp_bt.motion.links import WAY_SAMPLES, way_samples
    from rfgrasp_bt.sim.world import load_world

    start, end = _PAST_THE_BASE
    world = load_world({"name": "line_branch_test", "targets": [], "objects": []}, seed=0)
    try:
        robot = world.robot
        q0 = robot.solve_ik(start, seed=_HOME)
        assert q0 is not None
        robot.reset_joints(q0)
        coarse = q0
        for k in range(1, WAY_SAMPLES + 1):
            coarse = robot.solve_ik(pose_interpolation(start, end, k / WAY_SAMPLES), seed=coarse)
            assert coarse is not None
        robots_own = line_joints(robot.solve_ik, start, end, q0)
        assert robots_own is not None
        assert np.max(np.abs(coarse - robots_own[-1])) > 1.0, "the coarse chain ends on another branch"

        samples = list(way_samples(robot, [end]))
        assert len(samples) == WAY_SAMPLES and all(pose is not None for _, pose, _ in samples)
        assert np.allclose(samples[-1][2], robots_own[-1], atol=1e-6)

        assert robot.command_tool_pose(end, linear=True)
        assert world.run_until_motion_done()
        assert np.allclose(robot.joint_positions(), samples[-1][2], atol=0.02), "the robot ends where it was checked"
    finally:
        world.close()


def test_a_leg_with_no_straight_line_is_checked_as_the_joint_move_taken_instead(robot: object) -> None:
    """Where a leg has no straight line the servo's route moves in joint space (``move_straight_or_joint``):
    ``way_samples`` hands those joints over (pose None), so ``way_clear`` checks the links where they go."""
    from rfgrasp_bt.ik.lines import line_joints
    from rfgrasp_bt.motion.links import JOINT_MOVE_STEP, way_samples

    here = robot.tool_pose()  # type: ignore[attr-defined]
    behind = top_down_pose(np.array([-0.45, 0.05, 0.30]), YAW)  # past the base: the line runs through its column
    assert line_joints(robot.solve_ik, here, behind, robot.joint_positions()) is None  # type: ignore[attr-defined]
    goal = robot.solve_ik(behind)  # type: ignore[attr-defined]
    assert goal is not None
    samples = list(way_samples(robot, [behind]))
    assert samples and all(pose is None for _, pose, _ in samples)
    assert np.allclose(samples[-1][2], goal)
    turns = np.diff(np.array([robot.joint_positions(), *(q for _, _, q in samples)]), axis=0)  # type: ignore[attr-defined]
    assert np.max(np.abs(turns)) <= JOINT_MOVE_STEP + 1e-9


def test_a_set_aside_spot_whose_release_puts_the_camera_on_a_box_is_passed_over(robot: object) -> None:
    """Stress multi_pile 682: the nearest free patch of table lay beside a tall box, and lowered to release there the
    wrist camera met the box's face. ``release_clear`` checks the whole arm at the release; ``free_spot_near`` then
    takes the nearest spot that passes."""
    from rfgrasp_bt.motion import tool_yaw
    from rfgrasp_bt.motion.spots import free_spot_near, release_clear
    from rfgrasp_bt.perception.heightmap import HeightMaps

    shape = (400, 600)  # the workspace at 2 mm, all of it seen empty
    maps = HeightMaps(
        color=np.zeros((*shape, 3), np.uint8),
        height=np.zeros(shape, np.float32),
        observed=np.ones(shape, bool),
        origin=np.array([-0.4, -0.6]),
        resolution=0.002,
    )
    target, tool_xy, height = np.array([0.2, 0.1, 0.02]), np.array([0.2, -0.1]), 0.12
    nearest = free_spot_near(maps, target, {}, tool_xy)
    assert nearest is not None
    yaw = tool_yaw(robot.tool_pose())  # type: ignore[attr-defined]
    q = robot.solve_ik(top_down_pose(np.array([nearest[0], nearest[1], height]), yaw))  # type: ignore[attr-defined]
    camera = tuple(s for s in arm_spheres() if s.name == "camera")
    box = voxel_cube(sphere_centres(q, WORKSPACE.base_pose(), spheres=camera)[0] + [0.0, 0.0, -0.03])

    assert not release_clear(robot, box, height)(nearest[:2])  # type: ignore[arg-type]
    spot = free_spot_near(maps, target, {}, tool_xy, release_clear(robot, box, height))  # type: ignore[arg-type]
    assert spot is not None and np.linalg.norm(spot[:2] - nearest[:2]) > 0.03
    assert release_clear(robot, box, height)(spot[:2])  # type: ignore[arg-type]
    nothing = voxel_cube(np.array([-0.3, -0.5, 0.05]))
    assert np.allclose(free_spot_near(maps, target, {}, tool_xy, release_clear(robot, nothing, height)), nearest)  # type: ignore[arg-type]

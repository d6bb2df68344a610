"""The RF seed's viewpoint and route: a view of the tag past the mapped boxes, reached over their tops."""

from __future__ import annotations

import numpy as np

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.kinematics import camera_pose
from rfgrasp_bt.planning import clear_viewpoint, look_at_viewpoint, over_the_top, straight_line_seed
from rfgrasp_bt.planning.obstacles import ObstacleBox
from rfgrasp_bt.planning.seed import TOOL_DROP, sight_is_clear

TAG = np.array([0.224, 0.159, 0.03])
#: A 22 cm tall box between the robot (base at x = -0.10) and the tag.
WALL = ObstacleBox(np.array([0.13, 0.16, 0.11]), np.array([0.05, 0.10, 0.11]))
START = np.eye(4)
START[:3, :3] = np.diag([1.0, -1.0, -1.0])
START[:3, 3] = (0.05, 0.0, 0.45)


def test_the_default_viewpoint_is_kept_when_nothing_is_in_the_way() -> None:
    default = look_at_viewpoint(TAG, START)
    np.testing.assert_allclose(clear_viewpoint(TAG, START, []), default)
    elsewhere = ObstacleBox(np.array([0.3, -0.3, 0.05]), np.array([0.03, 0.03, 0.05]))
    np.testing.assert_allclose(clear_viewpoint(TAG, START, [elsewhere]), default)


def test_a_box_in_front_of_the_tag_turns_the_viewpoint_to_a_clear_side() -> None:
    default = look_at_viewpoint(TAG, START)
    assert not sight_is_clear(default[:3, 3], TAG, [WALL]), "leaning toward the robot looks through the box"
    pose = clear_viewpoint(TAG, START, [WALL])
    assert sight_is_clear(pose[:3, 3], TAG, [WALL])
    looking = pose[:3, 2]
    to_tag = (TAG - pose[:3, 3]) / np.linalg.norm(TAG - pose[:3, 3])
    assert float(looking @ to_tag) > 0.999, "the camera looks at the tag"


def test_a_box_holding_the_tag_does_not_block_its_views() -> None:
    pile = ObstacleBox(TAG.copy(), np.array([0.05, 0.05, 0.04]))
    np.testing.assert_allclose(clear_viewpoint(TAG, START, [pile]), look_at_viewpoint(TAG, START))


def test_the_route_goes_over_the_box_when_the_straight_line_would_hit_it() -> None:
    low = np.array([0.05, 0.07, 0.33])
    goal = clear_viewpoint(TAG, START, [WALL])[:3, 3]
    via = over_the_top(low, goal, TAG, [WALL])
    assert len(via) == 2
    top = WALL.center[2] + WALL.half_extents[2]
    for point in via:
        assert point[2] >= top + TOOL_DROP, "the tool under the camera clears the box top"
    assert over_the_top(START[:3, 3], START[:3, 3] + [0.0, 0.1, 0.0], TAG, [WALL]) == []


def test_the_seed_follows_the_via_points() -> None:
    q0 = np.array([0.0, -1.9, 1.9, -1.57, -1.57, 0.0])
    start = camera_pose(q0, WORKSPACE.base_pose())
    goal = start.copy()
    goal[:3, 3] += (0.0, 0.15, 0.0)
    via = [start[:3, 3] + (0.0, 0.0, 0.10), goal[:3, 3] + (0.0, 0.0, 0.10)]
    seed = straight_line_seed(q0, goal, 10, 0.12, via=via)
    heights = [camera_pose(q, WORKSPACE.base_pose())[2, 3] for q in seed]
    assert max(heights) > start[2, 3] + 0.05, "up first, as the polyline goes"

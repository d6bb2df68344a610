"""WorkspaceMap on exact synthetic frames: occluded regions, belief update, termination, collisions."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_scenes import Box, Scene, view

from rfgrasp_bt.config import WORKSPACE, ServoingConfig
from rfgrasp_bt.perception import (
    CRITERION_BOTH,
    CRITERION_TRACE,
    CRITERION_VISIBILITY,
    WorkspaceMap,
)
from rfgrasp_bt.perception.heightmap import without_spheres
from rfgrasp_bt.viz.logger import RerunLogger

EYE_WEST = np.array([-0.35, 0.0, 0.50])


def _inside_workspace(point: np.ndarray) -> bool:
    return (
        WORKSPACE.x_range[0] <= point[0] <= WORKSPACE.x_range[1]
        and WORKSPACE.y_range[0] <= point[1] <= WORKSPACE.y_range[1]
        and WORKSPACE.z_range[0] <= point[2] <= WORKSPACE.z_range[1]
    )


def _assert_behind(region_mean: np.ndarray, box: Box, eye: np.ndarray) -> None:
    """The sight line from the camera to the region's mean enters the box before reaching the mean."""
    assert _inside_workspace(region_mean)
    entry = box.ray_entry(eye, region_mean - eye)
    assert entry < 1.0, f"mean {region_mean} is not behind {box} seen from {eye}"
    box_centre = (np.array(box.low) + np.array(box.high)) / 2
    assert np.linalg.norm(region_mean - eye) > np.linalg.norm(box_centre - eye)


@pytest.mark.parametrize("voxel_size", [0.01, 0.02])
def test_one_occluder_gives_one_region_behind_it(voxel_size: float) -> None:
    box = Box.on_table((0.05, 0.0), (0.06, 0.20, 0.15))
    world_map = WorkspaceMap(voxel_size=voxel_size)
    world_map.integrate(view(Scene([box]), EYE_WEST, (0.1, 0.0, 0.0)))
    regions = world_map.occluded_regions()
    assert len(regions) == 1
    _assert_behind(regions[0].mean, box, EYE_WEST)
    assert regions[0].trace == pytest.approx(np.trace(regions[0].covariance))
    assert not regions[0].is_target  # no tag given


def test_two_separated_occluders_give_two_regions() -> None:
    left = Box.on_table((0.05, -0.25), (0.06, 0.15, 0.15))
    right = Box.on_table((0.05, 0.25), (0.06, 0.15, 0.15))
    eye = np.array([-0.40, 0.0, 0.60])
    world_map = WorkspaceMap()
    world_map.integrate(view(Scene([left, right]), eye, (0.1, 0.0, 0.0), fov_deg=90.0))
    regions = world_map.occluded_regions(tag_position=np.array([0.15, 0.25, 0.03]))
    assert len(regions) == 2
    by_side = sorted(regions, key=lambda r: r.mean[1])
    _assert_behind(by_side[0].mean, left, eye)
    _assert_behind(by_side[1].mean, right, eye)
    assert [r.is_target for r in by_side] == [False, True]
    assert by_side[1].distance_to_tag == 0.0


def test_fully_observed_empty_table_has_no_region() -> None:
    world_map = WorkspaceMap()
    frame = view(Scene(), (0.0, 0.0, 1.25), (0.0, 0.0, 0.0), fov_deg=80.0)
    world_map.integrate(frame)
    assert world_map.occluded_regions() == []
    assert world_map.grid.observed.mean() > 0.99
    assert len(world_map.occupied_points()) == 0  # the table top is the map's floor, not an obstacle


def test_unexplored_space_is_not_occluded() -> None:
    """An occluder no camera has looked at leaves no region: never-seen space is only unexplored."""
    box = Box.on_table((0.25, 0.40), (0.06, 0.10, 0.15))
    world_map = WorkspaceMap()
    world_map.integrate(view(Scene([box]), (-0.30, -0.40, 0.40), (-0.20, -0.40, 0.0), fov_deg=50.0))
    assert world_map.grid.unknown.mean() > 0.5
    assert world_map.occluded_regions() == []
    frontiers = world_map.frontiers()
    assert len(frontiers) > 0
    index = world_map.grid.index_of(frontiers)
    assert world_map.grid.unknown[index[:, 0], index[:, 1], index[:, 2]].all()


def test_second_view_lowers_trace_and_raises_visibility_near_the_tag() -> None:
    box = Box.on_table((0.05, 0.0), (0.06, 0.30, 0.18))
    scene = Scene([box])
    tag = np.array([0.14, 0.02, 0.03])
    world_map = WorkspaceMap()
    world_map.integrate(view(scene, EYE_WEST, (0.1, 0.0, 0.0)))
    first = world_map.target_region(tag)
    assert first is not None and first.distance_to_tag == 0.0
    fraction_before = world_map.visible_fraction(tag, ServoingConfig().vicinity)

    world_map.integrate(view(scene, (0.30, 0.45, 0.45), tag))  # from the side, looking behind the box
    second = world_map.target_region(tag)
    assert second is not None
    assert second.trace < first.trace
    assert second.voxel_count < first.voxel_count
    assert world_map.visible_fraction(tag, ServoingConfig().vicinity) > fraction_before + 0.3


def _hand_built(occluded_box: tuple[tuple[int, int, int], tuple[int, int, int]], seen_layers_from: int | None = None):
    """A map whose state is set voxel by voxel: one occluded block, optionally some layers seen."""
    world_map = WorkspaceMap()
    (x0, y0, z0), (x1, y1, z1) = occluded_box
    world_map.grid.shadowed[x0:x1, y0:y1, z0:z1] = True
    if seen_layers_from is not None:
        world_map.grid.weight[:, :, seen_layers_from:] = 1.0
    world_map.invalidate()
    return world_map


def _voxel_centre(world_map: WorkspaceMap, index: tuple[int, int, int]) -> np.ndarray:
    return world_map.grid.centre_of(np.array(index))


def test_termination_by_trace_on_a_small_region_around_the_tag() -> None:
    # A 6 x 6 x 12 cm hidden block around the tag, nothing seen: trace = (0.06^2 + 0.06^2 + 0.12^2)/12.
    world_map = _hand_built(((37, 57, 0), (43, 63, 12)))
    tag = _voxel_centre(world_map, (40, 60, 6))
    result = world_map.termination(tag, ServoingConfig())
    assert result.trace == pytest.approx((0.06**2 * 2 + 0.12**2) / 12, rel=0.01)
    assert result.visible_fraction == 0.0
    assert (result.done, result.criterion) == (True, CRITERION_TRACE)
    stricter = world_map.termination(tag, ServoingConfig(rho_sigma=0.001))
    assert (stricter.done, stricter.criterion) == (False, None)


def test_termination_by_visibility_under_a_large_region() -> None:
    # A 30 x 30 x 20 cm hidden block (trace well above rho_sigma) and all space above 5 cm seen.
    world_map = _hand_built(((25, 45, 0), (55, 75, 20)), seen_layers_from=5)
    tag = _voxel_centre(world_map, (40, 60, 2))
    result = world_map.termination(tag)
    assert result.trace > ServoingConfig().rho_sigma
    assert result.visible_fraction > ServoingConfig().rho_v
    assert (result.done, result.criterion) == (True, CRITERION_VISIBILITY)


def test_termination_waits_while_the_tag_is_hidden_in_a_large_region() -> None:
    world_map = _hand_built(((25, 45, 0), (55, 75, 20)), seen_layers_from=20)
    tag = _voxel_centre(world_map, (40, 60, 2))
    result = world_map.termination(tag)
    assert result.visible_fraction <= ServoingConfig().rho_v
    assert (result.done, result.criterion) == (False, None)
    # Seeing the top layers of the vicinity flips it: the paper's "item under a cover" case.
    world_map.grid.weight[:, :, 6:] = 1.0
    world_map.invalidate()
    assert world_map.termination(tag).criterion == CRITERION_VISIBILITY


def test_termination_both_criteria_and_far_regions() -> None:
    world_map = _hand_built(((37, 57, 0), (43, 63, 12)), seen_layers_from=6)
    tag = _voxel_centre(world_map, (40, 60, 3))
    assert world_map.termination(tag).criterion == CRITERION_BOTH
    # The same small region 40 cm from an unseen tag must not end the search.
    far_map = _hand_built(((37, 57, 0), (43, 63, 12)))
    far_tag = _voxel_centre(far_map, (40, 100, 3))
    result = far_map.termination(far_tag)
    assert result.trace == float("inf")
    assert (result.done, result.criterion) == (False, None)
    # And an empty map (no frame yet) is never done.
    assert not WorkspaceMap().termination(tag).done


def test_termination_on_rendered_scenes() -> None:
    tag = np.array([0.15, 0.0, 0.02])
    hidden = WorkspaceMap()
    hidden.integrate(view(Scene([Box.on_table((0.05, 0.0), (0.05, 0.40, 0.25))]), EYE_WEST, (0.1, 0.0, 0.0)))
    assert not hidden.termination(tag).done
    in_view = WorkspaceMap()
    in_view.integrate(view(Scene([Box.on_table((0.15, 0.0), (0.04, 0.04, 0.04))]), EYE_WEST, (0.1, 0.0, 0.0)))
    assert in_view.termination(tag).criterion in (CRITERION_VISIBILITY, CRITERION_BOTH)


def test_removed_object_leaves_the_map_with_the_next_frame() -> None:
    box = Box.on_table((0.05, 0.0), (0.06, 0.20, 0.15))
    eye, target = EYE_WEST, (0.1, 0.0, 0.0)
    world_map = WorkspaceMap()
    with_box = view(Scene([box]), eye, target)
    for _ in range(12):  # saturate the weights
        world_map.integrate(with_box)
    assert len(world_map.occluded_regions()) == 1
    world_map.integrate(view(Scene([]), eye, target))
    assert world_map.occluded_regions() == []
    assert len(world_map.occupied_points()) == 0
    assert world_map.heightmaps().height.max() < 0.005


def test_pixels_inside_ignored_spheres_are_not_fused() -> None:
    """Self-filtering: a box inside the arm's spheres leaves neither obstacle nor shadow."""
    box = Box.on_table((0.05, 0.0), (0.06, 0.10, 0.10))
    frame = view(Scene([box]), EYE_WEST, (0.1, 0.0, 0.0))
    filtered = WorkspaceMap()
    filtered.integrate(without_spheres(frame, np.array([[0.05, 0.0, 0.05, 0.12]])))
    assert filtered.occluded_regions() == []
    assert len(filtered.occupied_points()) == 0
    unfiltered = WorkspaceMap()
    unfiltered.integrate(frame)
    assert len(unfiltered.occluded_regions()) == 1


def test_obstacle_distance_near_a_box() -> None:
    box = Box.on_table((0.05, 0.0), (0.06, 0.20, 0.15))
    world_map = WorkspaceMap()
    world_map.integrate(view(Scene([box]), EYE_WEST, (0.1, 0.0, 0.0)))
    # 10 cm in front of the face the camera sees; above the map, over the box's top.
    d = world_map.obstacle_distance(np.array([[-0.08, 0.0, 0.08], [0.05, 0.0, 0.60], [0.05, 0.0, 0.10]]))
    assert d[0] == pytest.approx(0.10, abs=0.015)
    assert d[1] == pytest.approx(0.45, abs=0.015)
    assert d[2] < 0.03  # the box centre, 3 cm behind the seen face
    assert np.isinf(WorkspaceMap().obstacle_distance(np.zeros((1, 3))))[0]
    hidden_too = world_map.obstacle_distance(np.array([[0.20, 0.0, 0.05]]), include_occluded=True)
    assert hidden_too[0] < world_map.obstacle_distance(np.array([[0.20, 0.0, 0.05]]))[0]


def test_bad_frames_are_refused_with_a_message() -> None:
    frame = view(Scene(), EYE_WEST, (0.1, 0.0, 0.0))
    bad = type(frame)(
        rgb=frame.rgb, depth=frame.depth[:, :10], intrinsics=frame.intrinsics, T_world_camera=frame.T_world_camera
    )
    with pytest.raises(ValueError, match="depth"):
        WorkspaceMap().integrate(bad)


class _RecordingLogger(RerunLogger):
    """Keeps what was logged, by entity path, so the test can look at the archetypes."""

    def __init__(self) -> None:
        logger, self.sink = RerunLogger.in_memory()
        super().__init__(logger.recording)
        self.logged: dict[str, list] = {}

    def log(self, entity_path: str, *archetypes, static: bool = False) -> None:
        self.logged.setdefault(entity_path, []).extend(archetypes)
        super().log(entity_path, *archetypes, static=static)


def test_log_writes_every_layer_with_the_target_highlighted() -> None:
    logger = _RecordingLogger()
    box = Box.on_table((0.05, 0.0), (0.06, 0.20, 0.15))
    world_map = WorkspaceMap()
    world_map.integrate(view(Scene([box]), EYE_WEST, (0.1, 0.0, 0.0)))
    world_map.log(logger, tag_position=np.array([0.15, 0.0, 0.03]))
    assert len(logger.sink.drain_as_bytes()) > 10_000
    logger.close()
    expected = {
        "perception/surface",
        "perception/occluded",
        "perception/unknown",
        "perception/frontiers",
        "perception/regions",
        "perception/target_region",
        "perception/vicinity",
        "perception/heightmap/color",
        "perception/heightmap/height",
    }
    assert expected <= set(logger.logged)
    ellipsoids = logger.logged["perception/target_region"][0]
    assert "target region, trace" in repr(ellipsoids)
    assert "visible" in repr(logger.logged["perception/vicinity"][0])


def test_a_wall_seen_only_from_the_side_may_reach_above_what_the_height_maps_show() -> None:
    wall = Box.on_table((0.10, 0.0), (0.03, 0.20, 0.25))
    low_eye, overhead = np.array([-0.20, 0.0, 0.08]), np.array([-0.05, 0.0, 0.60])
    world_map = WorkspaceMap()
    world_map.integrate(view(Scene([wall]), low_eye, (0.10, 0.0, 0.0)))
    seen_top = world_map.heightmaps().highest_along(np.array([0.10, -0.05]), np.array([0.10, 0.05]), 0.01)
    cautious = world_map.cautious_heightmaps()
    possible_top = cautious.highest_along(np.array([0.10, -0.05]), np.array([0.10, 0.05]), 0.01)
    assert seen_top < 0.20, "the frame cuts the wall off well below its top"
    assert possible_top >= 0.25, "nothing above the seen face was seen free: the wall may go on up"
    assert cautious.highest_along(np.array([0.0, -0.1]), np.array([0.0, 0.1]), 0.01) < 0.005, "the table it saw"
    behind = np.array([0.2, 0.0])
    assert world_map.heightmaps().highest_along(behind, behind, 0.01) < 0.005
    assert cautious.highest_along(behind, behind, 0.01) >= WORKSPACE.z_range[1] - 0.01, (
        "in the wall's shadow no frame saw the table or free space: something may stand there, up to the map's top"
    )

    world_map.integrate(view(Scene([wall]), overhead, (0.10, 0.0, 0.0)))
    from_above = world_map.cautious_heightmaps()
    seen_from_above = from_above.highest_along(np.array([0.10, -0.05]), np.array([0.10, 0.05]), 0.01)
    assert seen_from_above == pytest.approx(0.25, abs=0.021), "seen from above, the top is where the camera saw it"


def test_the_wall_map_raises_a_wall_seen_from_the_side_but_not_the_space_no_frame_saw_into() -> None:
    """What the wrist above a grasp must clear (stress single_target 1186: it came down on a box top no frame saw;
    the cautious map's unseen columns, by the arm's base, stand at the map's top and would block every grasp)."""
    wall = Box.on_table((0.10, 0.0), (0.03, 0.20, 0.25))
    world_map = WorkspaceMap()
    world_map.integrate(view(Scene([wall]), np.array([-0.20, 0.0, 0.08]), (0.10, 0.0, 0.0)))
    walls, cautious = world_map.wall_heightmaps(), world_map.cautious_heightmaps()
    along = (np.array([0.10, -0.05]), np.array([0.10, 0.05]), 0.01)
    assert walls.highest_along(*along) == cautious.highest_along(*along) >= 0.25, "the wall may go on up"
    behind = np.array([0.2, 0.0])
    assert cautious.highest_along(behind, behind, 0.01) >= WORKSPACE.z_range[1] - 0.01
    assert walls.highest_along(behind, behind, 0.01) < 0.005, "nothing occupied there: as the height map has it"


def test_a_sphere_reaches_into_unseen_space_only_where_no_frame_saw_down_to_it() -> None:
    """The servo's check before each waypoint (paper M4N13/25: a box no frame had seen, the palm into it)."""
    wall = Box.on_table((0.10, 0.0), (0.03, 0.20, 0.25))
    world_map = WorkspaceMap()
    world_map.integrate(view(Scene([wall]), np.array([-0.20, 0.0, 0.45]), (0.10, 0.0, 0.0)))
    radius = np.array([0.04, 0.04, 0.04])
    in_front = np.array([[0.0, 0.0, 0.10], [0.0, 0.0, 0.20], [0.0, 0.0, 0.35]])
    assert np.all(world_map.unseen_depth(in_front, radius) < 0.0), "the table between the camera and the wall was seen"
    behind = np.array([[0.25, 0.0, 0.10], [0.25, 0.0, 0.20], [0.25, 0.0, 0.45]])
    depth = world_map.unseen_depth(behind, radius)
    assert depth[0] > depth[1] > 0.0, "in the wall's shadow: the lower, the deeper into space no frame saw"
    assert depth[2] < 0.0, "above the map's top nothing is unseen"
    assert np.all(np.isneginf(world_map.unseen_depth(np.array([[2.0, 0.0, 0.1]]), radius[:1]))), "outside the map"


def test_the_arm_mask_tests_each_sphere_over_its_own_pixels_and_drops_the_same_ones() -> None:
    """without_spheres tests a sphere only where its bounding cube projects; the result is the whole-image test's."""
    from rfgrasp_bt.perception.heightmap import world_image

    box = Box.on_table((0.05, 0.0), (0.06, 0.10, 0.10))
    frame = view(Scene([box]), EYE_WEST, (0.1, 0.0, 0.0))
    spheres = np.array(
        [
            [0.05, 0.0, 0.05, 0.05],  # on the box, in view
            [0.30, 0.25, 0.0, 0.08],  # on the table at the image's edge
            [-0.35, 0.0, 0.50, 0.06],  # around the camera itself
            [-0.60, 0.0, 0.70, 0.05],  # behind it
        ]
    )
    points, valid = world_image(frame)
    inside = np.zeros(valid.shape, dtype=bool)
    for centre_radius in spheres.astype(np.float32):
        offset = points - centre_radius[:3]
        inside |= np.einsum("hwi,hwi->hw", offset, offset) <= centre_radius[3] ** 2
    masked = without_spheres(frame, spheres)
    assert np.array_equal(masked.depth, np.where(valid & ~inside, frame.depth, 0.0).astype(np.float32))
    assert np.count_nonzero(frame.depth) > np.count_nonzero(masked.depth) > 0

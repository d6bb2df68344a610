"""Heightmaps, the RF crop and kernel, and the baseline's green-pixel attention on exact frames."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_scenes import GREEN, Box, Scene, view

from rfgrasp_bt.config import GraspingConfig, ServoingConfig
from rfgrasp_bt.perception import (
    WorkspaceMap,
    count_green_pixels,
    green_mask,
    rf_crop,
    rf_kernel,
    sees_green_target,
)

BLOCKS = [
    Box.on_table((0.10, -0.20), (0.05, 0.05, 0.05), color=(200, 40, 40)),
    Box.on_table((-0.05, 0.10), (0.04, 0.08, 0.12), color=(40, 40, 200)),
    Box.on_table((0.20, 0.25), (0.06, 0.03, 0.025), color=GREEN),
]


def _fused_map(scene: Scene) -> WorkspaceMap:
    world_map = WorkspaceMap()
    for eye in [(-0.30, 0.0, 0.60), (0.05, -0.40, 0.55), (0.05, 0.45, 0.55), (0.35, 0.0, 0.60)]:
        world_map.integrate(view(scene, eye, (0.05, 0.0, 0.0)))
    return world_map


def _footprint_cells(maps, box: Box, inset: float) -> tuple[slice, slice]:
    low = maps.world_to_pixel(np.array(box.low[:2]) + inset)
    high = maps.world_to_pixel(np.array(box.high[:2]) - inset)
    return slice(low[0], high[0] + 1), slice(low[1], high[1] + 1)


def test_heights_match_block_tops_within_one_voxel() -> None:
    maps = _fused_map(Scene(BLOCKS)).heightmaps()
    assert maps.resolution == GraspingConfig().heightmap_resolution
    assert maps.shape == (400, 600)
    for box in BLOCKS:
        rows, cols = _footprint_cells(maps, box, inset=0.004)
        top = maps.height[rows, cols]
        assert maps.observed[rows, cols].all()
        np.testing.assert_allclose(top, box.high[2], atol=0.01)  # one voxel
        np.testing.assert_allclose(np.median(top), box.high[2], atol=0.001)
        assert (maps.color[rows, cols] == box.color).all(axis=-1).mean() > 0.95
    # Open table between the blocks is at height 0.
    table = maps.world_to_pixel(np.array([0.30, -0.40]))
    assert maps.height[table[0], table[1]] == pytest.approx(0.0, abs=1e-4)


def test_pixel_world_helpers_round_trip() -> None:
    maps = WorkspaceMap().heightmaps()
    xy = np.array([[0.1234, -0.4321], [-0.399, 0.599]])
    rc = maps.world_to_pixel(xy)
    assert maps.contains(rc).all()
    np.testing.assert_allclose(maps.pixel_to_world(rc), xy, atol=maps.resolution / 2 + 1e-12)
    np.testing.assert_allclose(maps.pixel_to_world(np.array([0, 0])), [-0.399, -0.599])


def test_other_resolutions_are_set_at_construction() -> None:
    coarse = WorkspaceMap(heightmap_resolution=0.004)
    assert coarse.heightmaps(0.004).shape == (200, 300)
    with pytest.raises(ValueError, match="heightmap_resolution=0.003"):
        coarse.heightmaps(0.003)


def test_rf_crop_is_centred_on_the_tag() -> None:
    maps = _fused_map(Scene(BLOCKS)).heightmaps()
    tag = np.array([0.1013, -0.2021, 0.03])
    crop = rf_crop(maps, tag[:2], GraspingConfig().crop_size)
    assert crop.shape == (55, 55)
    centre = np.array(crop.shape) // 2
    np.testing.assert_allclose(crop.pixel_to_world(centre), tag[:2], atol=crop.resolution / 2)
    np.testing.assert_array_equal(crop.world_to_pixel(tag[:2]), centre)
    # The red 5 cm block under the tag fills the crop's middle, the table its border.
    assert crop.height[centre[0], centre[1]] == pytest.approx(0.05, abs=0.002)
    assert crop.height[0, 0] == pytest.approx(0.0, abs=0.002)
    np.testing.assert_array_equal(crop.height, maps.height[crop_slices(maps, crop)])


def crop_slices(maps, crop) -> tuple[slice, slice]:
    start = np.round((crop.origin - maps.origin) / maps.resolution).astype(int)
    return slice(start[0], start[0] + crop.shape[0]), slice(start[1], start[1] + crop.shape[1])


def test_rf_crop_pads_at_the_table_edge() -> None:
    maps = _fused_map(Scene(BLOCKS)).heightmaps()
    corner = np.array([-0.395, 0.595])
    crop = rf_crop(maps, corner, 0.11)
    centre = np.array(crop.shape) // 2
    np.testing.assert_allclose(crop.pixel_to_world(centre), corner, atol=crop.resolution / 2)
    assert not crop.observed[:10, :].any()  # beyond x = -0.4
    assert not crop.observed[:, -10:].any()  # beyond y = 0.6
    assert (crop.height[:10, :] == 0).all() and (crop.color[:10, :] == 0).all()
    assert crop.observed[centre[0] :, : centre[1]].all()


def test_rf_kernel_peaks_at_the_tag_with_the_rf_spread() -> None:
    kernel = rf_kernel((55, 55), center=(27, 27), std=(4.0, 8.0))
    assert kernel.dtype == np.float32
    assert np.unravel_index(np.argmax(kernel), kernel.shape) == (27, 27)
    assert kernel[27, 27] == pytest.approx(1.0)
    assert kernel[31, 27] == pytest.approx(np.exp(-0.5), rel=1e-5)  # one std along rows
    assert kernel[27, 35] == pytest.approx(np.exp(-0.5), rel=1e-5)  # one std along columns
    wider = rf_kernel((55, 55), center=(27, 27), std=16.0)
    assert wider.sum() > kernel.sum()  # a less certain tag spreads attention wider


def test_green_mask_finds_only_green() -> None:
    image = np.array(
        [
            [GREEN, (0, 255, 0), (90, 160, 80)],
            [(150, 150, 150), (200, 40, 40), (30, 30, 200)],
            [(10, 30, 10), (255, 255, 0), (0, 200, 200)],
        ],
        dtype=np.uint8,
    )
    expected = np.array([[True, True, True], [False, False, False], [False, False, False]])
    np.testing.assert_array_equal(green_mask(image), expected)


def test_baseline_switches_on_more_than_100_green_pixels() -> None:
    target = Box.on_table((0.20, 0.0), (0.04, 0.04, 0.04), color=GREEN)
    close = view(Scene([target]), (-0.10, 0.0, 0.40), (0.20, 0.0, 0.0))
    assert count_green_pixels(close) > 100
    assert sees_green_target(close, ServoingConfig())
    # Behind a tall wall only a sliver shows; with a huge threshold even the close view does not count.
    wall = Box.on_table((0.12, 0.0), (0.02, 0.30, 0.20))
    hidden = view(Scene([target, wall]), (-0.10, 0.0, 0.40), (0.20, 0.0, 0.0))
    assert count_green_pixels(hidden) <= 100
    assert not sees_green_target(hidden)
    assert not sees_green_target(close, ServoingConfig(baseline_green_pixels=10**6))


def test_highest_along_reads_the_tallest_block_in_the_corridor() -> None:
    maps = _fused_map(Scene(BLOCKS)).heightmaps()
    # From beside the red block to beyond the blue one (12 cm tall, at (-0.05, 0.10)).
    across_blue = maps.highest_along(np.array([-0.05, -0.10]), np.array([-0.05, 0.30]), 0.03)
    assert across_blue == pytest.approx(0.12, abs=0.01)
    clear = maps.highest_along(np.array([0.30, -0.30]), np.array([0.35, 0.30]), 0.02)
    assert clear < 0.01
    outside = maps.highest_along(np.array([5.0, 5.0]), np.array([6.0, 5.0]), 0.05)
    assert outside == 0.0


def test_highest_along_a_point_reads_the_disc_round_it() -> None:
    from dataclasses import replace

    from rfgrasp_bt.perception.heightmap import HeightMaps

    maps = _fused_map(Scene(BLOCKS)).heightmaps()
    flat = replace(maps, height=np.zeros_like(maps.height))
    flat.height[tuple(flat.world_to_pixel(np.array([0.10, 0.125])))] = 0.2  # 2.5 cm from the point along y
    flat.height[tuple(flat.world_to_pixel(np.array([0.12, 0.12])))] = 0.3  # 2.8 cm from it, diagonally
    point = np.array([0.10, 0.10])
    assert isinstance(flat, HeightMaps)
    assert flat.highest_along(point, point, 0.03) == pytest.approx(0.3), "the whole disc, not a line along x"
    assert flat.highest_along(point, point, 0.026) == pytest.approx(0.2), "the disc's corners left out"
    assert flat.highest_along(point, point, 0.02) == 0.0


def test_surface_distance_is_the_distance_to_the_nearest_column_top_or_face() -> None:
    """What a wrist sphere must keep from a height map: straight down to a top, sideways to a face, capped."""
    from dataclasses import replace

    maps = _fused_map(Scene(BLOCKS)).heightmaps()
    flat = replace(maps, height=np.zeros_like(maps.height))
    box = flat.world_to_pixel(np.array([[0.10, 0.10], [0.15, 0.15]]))
    flat.height[box[0, 0] : box[1, 0], box[0, 1] : box[1, 1]] = 0.20  # a 5 cm box top, 20 cm over the table
    points = np.array(
        [
            [0.125, 0.125, 0.25],  # 5 cm over the top's middle
            [0.125, 0.03, 0.10],  # 7 cm beside a face, below the top
            [0.125, 0.07, 0.23],  # 3 cm out from the top's edge and 3 cm over it
            [-0.20, -0.20, 0.04],  # over bare table
            [0.125, 0.125, 0.15],  # inside the box
        ]
    )
    distance = flat.surface_distance(points, 0.08)
    assert distance[0] == pytest.approx(0.05, abs=0.003)
    assert distance[1] == pytest.approx(0.07, abs=0.003)
    assert distance[2] == pytest.approx(np.hypot(0.03, 0.03), abs=0.003)
    assert distance[3] == pytest.approx(0.04, abs=1e-9), "the table top under it"
    assert distance[4] == 0.0
    assert flat.surface_distance(np.array([[0.125, 0.125, 0.5]]), 0.08)[0] == 0.08, "no nearer than the reach"

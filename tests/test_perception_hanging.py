"""What hangs from the jaws after a lift, from the wrist camera's frame: a fold the opening reads as empty jaws."""

from __future__ import annotations

import numpy as np
from synthetic_scenes import Box, Scene, view

from rfgrasp_bt.perception.hanging import MIN_HANGING_PIXELS, hanging_pixels, something_hangs
from rfgrasp_bt.perception.heightmap import HeightMapFusion

TOOL = np.array([0.20, 0.0, 0.40])
EYE = TOOL + np.array([0.0, -0.07, 0.06])  # the wrist camera, beside and above the jaws, looking down
LOOK_AT = np.array([0.20, 0.02, 0.0])
WALL = Box.on_table((0.27, 0.0), (0.04, 0.20, 0.22))  # a tall box beside the lifted jaws, in the map
COVER = Box((0.17, -0.03, 0.25), (0.23, 0.03, 0.37))  # the cover, hanging from the jaws


def _map_before() -> object:
    """The map fused before the pinch: the wall and the table, nothing hanging."""
    fusion = HeightMapFusion()
    fusion.integrate(view(Scene([WALL]), EYE, LOOK_AT))
    fusion.integrate(view(Scene([WALL]), np.array([0.10, 0.0, 0.60]), np.array([0.25, 0.0, 0.0])))
    return fusion.maps()


def test_a_cover_hanging_below_the_jaws_is_seen() -> None:
    frame = view(Scene([WALL, COVER]), EYE, LOOK_AT)
    assert hanging_pixels(frame, TOOL, _map_before()) > 10 * MIN_HANGING_PIXELS
    assert something_hangs(frame, TOOL, _map_before())


def test_what_the_map_shows_below_the_jaws_does_not_hang_from_them() -> None:
    frame = view(Scene([WALL]), EYE, LOOK_AT)
    assert hanging_pixels(frame, TOOL, _map_before()) < MIN_HANGING_PIXELS / 10
    assert not something_hangs(frame, TOOL, _map_before())

"""The cover grasp's choice of what to pinch (:mod:`rfgrasp_bt.grasping.top_surface`), on box-world frames."""

from __future__ import annotations

import numpy as np
from fakes import Box, BoxWorld

from rfgrasp_bt.grasping.top_surface import find_top_surface_grasp

TARGET = Box("target", np.array([0.1, 0.0, 0.025]), np.full(3, 0.025), "t")


def _frame(*boxes: Box):
    world = BoxWorld([TARGET, *boxes])
    world.robot.pose[:3, 3] = (0.1, 0.0, 0.42)
    return world.camera.capture()


def _frame_over(xy: np.ndarray, *boxes: Box):
    """A look-down frame from 42 cm over ``xy``."""
    world = BoxWorld([TARGET, *boxes])
    world.robot.pose[:3, 3] = (float(xy[0]), float(xy[1]), 0.42)
    return world.camera.capture()


def test_a_tall_box_beside_the_target_is_not_grasped_by_its_flat_top() -> None:
    """Stress soft_cover seeds 56, 72, 75, 87: the highest surface near the target was a tall box's top, and
    three grasps there held nothing. The fold lying over the target is what the jaws can close around."""
    fold = Box("fold", np.array([0.1, 0.0, 0.06]), np.array([0.006, 0.06, 0.01]))
    tall = Box("tall", np.array([0.1, 0.13, 0.10]), np.array([0.06, 0.11, 0.10]))  # its edge 2 cm from the target
    grasp = find_top_surface_grasp(_frame(fold, tall), TARGET.center, 0.08)
    assert grasp is not None
    assert abs(grasp.position[0] - 0.1) < 0.006 and abs(grasp.position[1]) < 0.05
    assert abs(grasp.position[2] - fold.top) < 0.005
    assert abs(np.cos(grasp.yaw)) > 0.95  # the jaws close along x, across the fold


def test_a_wide_flat_top_gives_no_grasp() -> None:
    slab = Box("slab", np.array([0.1, 0.0, 0.065]), np.array([0.15, 0.15, 0.015]))
    assert find_top_surface_grasp(_frame(slab), TARGET.center, 0.08) is None


def test_a_narrow_bar_is_pinched_across_but_a_wide_one_is_not() -> None:
    """What the jaws close on must fit between them as a whole, along the closing axis."""
    bar = Box("bar", np.array([0.1, 0.0, 0.10]), np.array([0.10, 0.015, 0.02]))  # lying across the target
    grasp = find_top_surface_grasp(_frame(bar), TARGET.center, 0.08)
    assert grasp is not None
    assert abs(grasp.position[2] - bar.top) < 0.005
    assert abs(np.sin(grasp.yaw)) > 0.95  # across the bar's 3 cm, not along its 20 cm
    wide = Box("wide", np.array([0.1, 0.0, 0.10]), np.array([0.10, 0.05, 0.02]))
    assert find_top_surface_grasp(_frame(wide), TARGET.center, 0.08) is None


def test_what_stands_in_a_camera_shadow_is_not_pinched() -> None:
    """Beside a tall bar lies table the camera cannot see: a finger might come down on anything there."""
    bar = Box("bar", np.array([0.1, 0.06, 0.10]), np.array([0.10, 0.015, 0.10]))
    grasp = find_top_surface_grasp(_frame(bar), TARGET.center, 0.08)
    assert grasp is not None
    assert abs(grasp.position[2] - TARGET.top) < 0.005  # the target beside it, not the bar


def test_an_item_as_wide_as_the_target_block_is_pinched_with_the_jaws_wide_open() -> None:
    grasp = find_top_surface_grasp(_frame(), TARGET.center, 0.08)
    assert grasp is not None
    assert grasp.opening == 0.08


def test_folds_close_together_are_pinched_with_the_narrow_opening() -> None:
    """Folds 4 cm apart: jaws opened 4.5 cm would come down on the next fold."""
    plate = Box("plate", np.array([0.1, 0.0, 0.052]), np.array([0.12, 0.10, 0.002]))
    folds = [
        Box(f"fold{i}", np.array([0.1 + dx, 0.0, 0.066]), np.array([0.006, 0.07, 0.012]))
        for i, dx in enumerate((-0.04, 0.0, 0.04))
    ]
    grasp = find_top_surface_grasp(_frame(plate, *folds), TARGET.center, 0.08)
    assert grasp is not None
    assert min(abs(grasp.position[0] - f.center[0]) for f in folds) < 0.006
    assert grasp.opening == 0.03


def test_a_divider_s_bare_top_is_not_pinched_but_a_fold_draped_over_one_is() -> None:
    """Stress soft_cover seeds 496, 527, 544: the highest spot near the target was a divider's bare 2 cm top, which
    the jaws span as they would a fold; three pinches each closed on the divider. What stands round it lies far
    lower: a wall's edge. A cover draped over the divider hangs high round its ridge and is still pinched."""
    fold = Box("fold", np.array([0.1, 0.0, 0.06]), np.array([0.006, 0.06, 0.01]))
    divider = Box("divider", np.array([0.1, 0.07, 0.09]), np.array([0.10, 0.01, 0.09]))  # 18 cm tall, 2 cm thick
    view = np.array([0.1, 0.03])  # both of the divider's sides in view
    grasp = find_top_surface_grasp(_frame_over(view, fold, divider), TARGET.center, 0.08)
    assert grasp is not None
    assert abs(grasp.position[2] - fold.top) < 0.005, "the fold over the target, not the divider's top 18 cm up"
    draped = [  # the cover's two sides hanging 4 cm out from the ridge, 13 cm up
        Box(f"side{k}", np.array([0.1, 0.07 + side * 0.04, 0.13]), np.array([0.10, 0.03, 0.005]))
        for k, side in enumerate((-1.0, 1.0))
    ]
    ridge = Box("ridge", np.array([0.1, 0.07, 0.19]), np.array([0.10, 0.01, 0.01]))  # the cover over its top
    grasp = find_top_surface_grasp(_frame_over(view, fold, divider, ridge, *draped), TARGET.center, 0.08)
    assert grasp is not None and abs(grasp.position[2] - ridge.top) < 0.005, "the cover draped over it is pinched"

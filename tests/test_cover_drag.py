"""Dragging a cover that leans on a box off it (``find_cover_drag``, the ``drag_cover`` skill)."""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest
from fakes import Box, BoxWorld
from ticking import tick_until_done

from rfgrasp_bt.grasping.cover_drag import DRAG_LENGTH, NO_DRAG, PRESS_DEPTH, START_RANGE, CoverDrag, find_cover_drag
from rfgrasp_bt.interfaces import TagEstimate
from rfgrasp_bt.perception.heightmap import HeightMaps
from rfgrasp_bt.skill import SkillContext, Status
from rfgrasp_bt.skills.manipulation import DragCover, RemoveCover

TARGET_XY = np.array([0.14, 0.38])
RES = 0.002


def _leaning_cover(leaning: bool = True) -> HeightMaps:
    """Stress soft_cover seed 568's look-down map, drawn: a cover rising from 3 cm at y = 0.285 to 19 cm at y = 0.40
    against a 23.5 cm box (y 0.42-0.48), two 2 cm folds across it, the target under it at ``TARGET_XY``. Not
    ``leaning``: the cover lies 6 cm high over the target and no box stands behind it."""
    origin = TARGET_XY - 0.4
    n = int(round(0.8 / RES))
    xy = origin + (np.stack(np.indices((n, n)), axis=-1) + 0.5) * RES
    x, y = xy[..., 0], xy[..., 1]
    height = np.zeros((n, n), dtype=np.float32)
    on_cover = (x > 0.02) & (x < 0.26) & (y > 0.285) & (y < 0.40)
    slope = 0.03 + (y - 0.285) / (0.40 - 0.285) * 0.16 if leaning else np.full_like(y, 0.06)
    folds = ((y > 0.29) & (y < 0.30)) | ((y > 0.335) & (y < 0.345))
    height[on_cover] = (slope + 0.02 * folds)[on_cover]
    if leaning:
        height[(x > 0.04) & (x < 0.16) & (y > 0.42) & (y < 0.48)] = 0.235
    color = np.zeros((n, n, 3), dtype=np.uint8)
    return HeightMaps(color=color, height=height, observed=np.ones((n, n), dtype=bool), origin=origin, resolution=RES)


def test_a_cover_leaning_on_a_box_is_dragged_away_from_the_box_from_behind_a_fold() -> None:
    maps = _leaning_cover()
    drag = find_cover_drag(maps, TARGET_XY)
    assert isinstance(drag, CoverDrag), drag
    heading = drag.end[:2] - drag.start[:2]
    assert np.linalg.norm(heading) == pytest.approx(DRAG_LENGTH, abs=1e-6)
    assert math.atan2(heading[1], heading[0]) == pytest.approx(-math.pi / 2, abs=math.pi / 8), "away from the box"
    ahead = float(TARGET_XY[1] - drag.start[1])
    assert START_RANGE[0] - 1e-9 <= ahead <= START_RANGE[1] + 1e-9, "on the near side of the target"
    tips = float(drag.start[2]) - 0.01
    across = np.array([-heading[1], heading[0]]) / DRAG_LENGTH
    under = maps.highest_along(drag.start[:2] - 0.011 * across, drag.start[:2] + 0.011 * across, 0.001)
    assert under >= 0.03 and tips == pytest.approx(under - PRESS_DEPTH, abs=0.003), "fingertips pressed on the cover"
    fold = maps.highest_along(
        drag.start[:2] + 0.005 * heading / DRAG_LENGTH, drag.start[:2] + 0.05 * heading / DRAG_LENGTH, 0.011
    )
    assert fold >= tips + 0.01, "a fold ahead of the fingertips to push"
    assert drag.end[1] < 0.285, "ends over the table beyond the cover"
    assert drag.anchor == pytest.approx(0.235)


def test_no_drag_without_something_taller_behind_or_over_unseen_table() -> None:
    assert find_cover_drag(_leaning_cover(leaning=False), TARGET_XY) == NO_DRAG[0], (
        "a cover lying free is pinched, not dragged"
    )
    maps = _leaning_cover()
    unseen = maps.observed.copy()
    unseen[:, maps.world_to_pixel(np.array([0.0, 0.27]))[1] :: -1] = False  # the table beyond the cover's foot
    blind = HeightMaps(maps.color, maps.height, unseen, maps.origin, maps.resolution)
    assert find_cover_drag(blind, TARGET_XY) == "no frame saw the way the fingertips would take"


def test_the_way_a_look_down_frame_did_not_see_is_read_from_the_fused_map() -> None:
    """Stress soft_cover seed 816: the look down over the target did not see the table the drag would end on, and
    every later grasp under the cover was refused. Filled from a coarser fused map whose earlier frames saw it (and
    nothing where neither saw), the drag is found; what the frame saw is kept."""
    maps = _leaning_cover()
    unseen = maps.observed.copy()
    beyond = maps.world_to_pixel(np.array([0.0, 0.27]))[1]
    unseen[:, beyond::-1] = False
    blind = HeightMaps(maps.color, maps.height, unseen, maps.origin, maps.resolution)
    coarse = 0.005
    n = int(round(0.6 / coarse))
    origin = TARGET_XY - np.array([0.3, 0.5])
    fused_height = np.zeros((n, n), dtype=np.float32)  # the table's cells; its cover cells are older, lower
    fused_seen = np.ones((n, n), dtype=bool)
    fused_seen[: n // 4] = False  # x below TARGET_XY[0] - 0.15: no frame saw there either
    fused = HeightMaps(np.zeros((n, n, 3), np.uint8), fused_height, fused_seen, origin, coarse)
    filled = blind.filled_from(fused)
    assert np.array_equal(filled.height[unseen], maps.height[unseen]), "what the frame saw is kept"
    far_corner = filled.world_to_pixel(np.array([TARGET_XY[0] - 0.2, 0.2]))
    assert not filled.observed[far_corner[0], far_corner[1]], "unseen on both stays unseen"
    drag = find_cover_drag(filled, TARGET_XY)
    assert isinstance(drag, CoverDrag), drag
    assert drag.end[1] < 0.285, "ends over the table the fused map saw"


def test_no_drag_where_the_palm_would_sweep_through_a_box_on_the_way() -> None:
    maps = _leaning_cover()
    height = maps.height.copy()
    xy = maps.pixel_to_world(np.stack(np.indices(maps.shape), axis=-1).astype(np.float64))
    height[(np.abs(xy[..., 0] - 0.14) < 0.2) & (xy[..., 1] > 0.18) & (xy[..., 1] < 0.24)] = 0.2  # a wall in front
    walled = HeightMaps(maps.color, height, maps.observed, maps.origin, maps.resolution)
    drag = find_cover_drag(walled, TARGET_XY)
    assert drag == "the palm or the wrist camera would meet the map on the way", "the drags past the wall cross it"


def test_in_the_simulator_the_dragged_cover_comes_off_the_box_and_is_then_pinched_off() -> None:
    """Stress soft_cover seed 568: the cover leans on a 23.5 cm box over the target; its plates stand steep and
    ``remove_cover`` finds nothing to pinch. ``drag_cover`` pulls it off the box (no contact but the fingers'),
    after which ``remove_cover`` pinches it and sets it aside. The estimate is the tag's true place with a 15 mm
    spread (the skill's input is the RF estimate; what is tested here is the drag)."""
    from rfgrasp_bt.sim.scenarios import generate_stress
    from rfgrasp_bt.sim.world import load_world

    py_trees.blackboard.Blackboard.clear()
    with load_world(generate_stress("soft_cover", seed=568), seed=568) as world:
        ctx = SkillContext(world)  # type: ignore[arg-type]
        epc = world.spec.targets[0]
        estimate = TagEstimate(epc, world.ground_truth.tag_position(epc), np.eye(3) * 0.015**2)

        def run(skill: py_trees.behaviour.Behaviour) -> Status:
            skill.setup(context=ctx)
            return tick_until_done(skill, world, max_ticks=900)

        def highest_plate() -> float:
            return max(float(pose[2, 3]) for pose in world.ground_truth.cover_poses()["cover"])

        remove = RemoveCover("remove", {"target": estimate})
        assert run(remove) == Status.FAILURE
        assert py_trees.blackboard.Blackboard.get("/cover_nothing_to_pinch") is True, remove.feedback_message
        assert highest_plate() > 0.15, "the cover leans on the box"
        drag = DragCover("drag", {"target": estimate})
        assert run(drag) == Status.SUCCESS, drag.feedback_message
        assert highest_plate() < 0.1, "the cover came down off the box"
        stops: list[None] = []
        forward_stop, world.robot.stop = world.robot.stop, lambda: stops.append(None)  # type: ignore[method-assign]
        drag.stop(Status.INVALID)  # its sequence resets it (stress soft_cover 1013: the jaws held the target then)
        world.robot.stop = forward_stop  # type: ignore[method-assign]
        assert not stops, "the drag had ended: its reset leaves the arm to whichever skill moves it now"
        assert world.metrics()["collisions"] == 0
        again = RemoveCover("remove again", {"target": estimate})
        assert run(again) == Status.SUCCESS, again.feedback_message
        assert "cover removed" in again.feedback_message
        assert py_trees.blackboard.Blackboard.get("/cover_nothing_to_pinch") is False


def test_the_skill_says_why_it_found_no_drag() -> None:
    """A cover lying flat over the target, nothing taller beside it: ``drag_cover`` fails and says why (the tree's
    next try pinches the cover instead), with the look down done and no contact."""
    py_trees.blackboard.Blackboard.clear()
    target = Box("target", np.array([0.1, 0.0, 0.025]), np.array([0.025, 0.025, 0.025]), epc="t")
    cover = Box("cover", np.array([0.1, 0.0, 0.055]), np.array([0.10, 0.10, 0.005]))
    world = BoxWorld([target, cover])
    skill = DragCover("drag", {"target": TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4)})
    skill.setup(context=SkillContext(world))
    assert tick_until_done(skill, world) == Status.FAILURE
    assert skill.feedback_message == f"no drag pulls the cover off: {NO_DRAG[0]}"
    np.testing.assert_allclose(world.robot.pose[:3, 3], (0.1, 0.0, 0.42), atol=1e-6), "looked down first"

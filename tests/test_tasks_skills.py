"""Fast tests of the task skills (rfid.py, manipulation.py) against the box world of :mod:`fakes`."""

from __future__ import annotations

import re
import time

import numpy as np
import py_trees
import pytest
from fakes import Box, BoxWorld
from py_trees.blackboard import Blackboard
from ticking import tick_until_done

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.eval.suite import project_path
from rfgrasp_bt.grasping.policy import GraspDecision, TriedGrasp
from rfgrasp_bt.grasping.report import GraspReport
from rfgrasp_bt.grasping.top_surface import find_top_surface_grasp
from rfgrasp_bt.interfaces import Place, TagEstimate
from rfgrasp_bt.motion import (
    CARRY_HEIGHT,
    MIN_CARRY_RADIUS,
    MotionScript,
    Pause,
    ToolMove,
    carry_waypoints,
    free_spot_near,
    set_aside_spot,
    top_down_pose,
)
from rfgrasp_bt.motion.script import BLOCKED_TICKS, MAX_STEP_TICKS
from rfgrasp_bt.perception.heightmap import HeightMaps
from rfgrasp_bt.perception.rf_reads import attributes_match, fuse_reads, tag_follows_tool
from rfgrasp_bt.skill import OFFLOAD, BlackboardRef, SkillContext, Status
from rfgrasp_bt.skills.manipulation import LOOK_BACK_HEIGHT, MoveHome, PlaceInBin, RemoveCover, SetAside
from rfgrasp_bt.skills.rfid import LocateRFID, SelectTargets, TagInGripper, TagInPlace, TagsInPlace


def _block(name: str, xy: tuple[float, float], half: float = 0.025, z0: float = 0.0, **tag) -> Box:
    center = np.array([xy[0], xy[1], z0 + half])
    return Box(name, center, np.full(3, half), tag.get("epc"), tag.get("attributes", {}))


BIN = Place("bin", np.array([0.2, -0.45, 0.10]), np.array([0.08, 0.08, 0.05]))
SET_ASIDE = Place("set_aside", np.array([0.2, 0.5, 0.0]), np.array([0.1, 0.08, 0.02]))


def run_skill(skill: py_trees.behaviour.Behaviour, world: BoxWorld, max_ticks: int = 2000) -> Status:
    """Tick one skill with the world stepping between ticks, as the runtime does."""
    skill.setup(context=SkillContext(world))
    return tick_until_done(skill, world, max_ticks)


def blackboard() -> py_trees.blackboard.Client:
    client = py_trees.blackboard.Client(name="test")
    for key in ("estimate", "targets"):
        client.register_key(key=key, access=py_trees.common.Access.WRITE)
    return client


@pytest.fixture(autouse=True)
def _clean_blackboard() -> None:
    py_trees.blackboard.Blackboard.clear()


def test_fused_estimate_is_tighter_than_each_read() -> None:
    rng = np.random.default_rng(1)
    truth = np.array([0.1, 0.2, 0.03])
    reads = [TagEstimate("t", truth + rng.normal(0, 0.01, 3), np.eye(3) * 1e-4) for _ in range(16)]
    fused = fuse_reads(reads)
    assert np.allclose(fused.covariance, np.eye(3) * 1e-4 / 16)
    assert np.linalg.norm(fused.position - truth) < 0.01


def test_locate_rfid_fuses_reads_into_the_blackboard() -> None:
    world = BoxWorld([_block("target", (0.1, 0.1), epc="target-0")])
    skill = LocateRFID("locate", {"tag": "target-0", "estimate": BlackboardRef("/estimate")})
    assert run_skill(skill, world) == Status.SUCCESS
    estimate = blackboard().get("estimate")
    assert np.linalg.norm(estimate.position - world.boxes[0].center) < 0.01
    assert estimate.std.max() < 0.005


def test_locate_rfid_fails_with_the_tags_it_did_see() -> None:
    world = BoxWorld([_block("other", (0.1, 0.1), epc="other-1")])
    skill = LocateRFID("locate", {"tag": "target-0", "estimate": BlackboardRef("/estimate"), "max_rounds": 4})
    assert run_skill(skill, world) == Status.FAILURE
    assert "'target-0' was not read in 4 localisation rounds" in skill.feedback_message
    assert "other-1" in skill.feedback_message


def test_attribute_query_matches_categories_and_dimensions() -> None:
    attrs = {"category": "bottle", "size": [0.05, 0.05, 0.12]}
    assert attributes_match(attrs, {"category": "bottle"}, 0.005)
    assert attributes_match(attrs, {"size": [0.052, 0.05, 0.12]}, 0.005)
    assert not attributes_match(attrs, {"size": [0.06, 0.05, 0.12]}, 0.005)
    assert not attributes_match(attrs, {"category": "can"}, 0.005)
    assert not attributes_match(attrs, {"colour": "red"}, 0.005)


def test_select_targets_lists_matching_tags_sorted() -> None:
    boxes = [
        _block("a", (0.0, 0.1), epc="b-2", attributes={"category": "bottle"}),
        _block("b", (0.1, 0.1), epc="c-1", attributes={"category": "can"}),
        _block("c", (0.2, 0.1), epc="b-1", attributes={"category": "bottle"}),
    ]
    skill = SelectTargets("select", {"query": {"category": "bottle"}, "targets": BlackboardRef("/targets")})
    assert run_skill(skill, BoxWorld(boxes)) == Status.SUCCESS
    assert blackboard().get("targets") == ["b-1", "b-2"]


def test_select_targets_reads_on_until_rounds_in_a_row_find_no_new_tag() -> None:
    """The reader misses ``b-1`` in its first seven rounds (stress prioritized_sorting 1106: at a 28 % miss rate one of
    five tags was missed in four rounds in a row, after which three quiet rounds ended the inventory)."""
    boxes = [
        _block("a", (0.0, 0.1), epc="b-2", attributes={"category": "bottle"}),
        _block("c", (0.2, 0.1), epc="b-1", attributes={"category": "bottle"}),
    ]
    world = BoxWorld(boxes)
    world.rfid.silent.add("b-1")
    rounds = 0
    heard = world.rfid.inventory

    def inventory() -> list:
        nonlocal rounds
        rounds += 1
        if rounds == 8:
            world.rfid.silent.discard("b-1")
        return heard()

    world.rfid.inventory = inventory  # type: ignore[method-assign]
    skill = SelectTargets("select", {"query": {"category": "bottle"}, "targets": BlackboardRef("/targets")})
    assert run_skill(skill, world) == Status.SUCCESS
    assert blackboard().get("targets") == ["b-1", "b-2"]
    assert rounds == 16, "eight quiet rounds after the last new tag"


def test_select_targets_fails_when_nothing_matches() -> None:
    boxes = [_block("b", (0.1, 0.1), epc="c-1", attributes={"category": "can"})]
    skill = SelectTargets("select", {"query": {"category": "bottle"}, "targets": BlackboardRef("/targets")})
    assert run_skill(skill, BoxWorld(boxes)) == Status.FAILURE
    assert "0 tag(s) match {'category': 'bottle'}" in skill.feedback_message
    assert "c-1 {'category': 'can'}" in skill.feedback_message


def test_motion_script_reports_unreachable_poses() -> None:
    world = BoxWorld([])
    world.robot.reachable = False
    script = MotionScript(world.robot, [ToolMove((0.9, 0.0, 0.2), label="far")])
    assert script.advance() == Status.FAILURE
    assert script.error == "step 'far': no IK solution for the tool at (0.90, 0.00, 0.20)"


class _StuckArm:
    """An arm that stops at ``stuck_at`` on its way (a link on something) and never settles there."""

    def __init__(self, stuck_at: tuple[float, float, float]) -> None:
        self.pose = top_down_pose(np.array(stuck_at), 0.0)
        self.stops = 0

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        return True

    def tool_pose(self) -> np.ndarray:
        return self.pose

    def joint_positions(self) -> np.ndarray:
        return np.zeros(6)

    def motion_done(self) -> bool:
        return False

    def gripper_opening(self) -> float:
        return 0.0

    def stop(self) -> None:
        self.stops += 1


def _advance_until_done(script: MotionScript) -> tuple[Status, int]:
    for ticks in range(1, MAX_STEP_TICKS + 10):
        status = script.advance()
        if status != Status.RUNNING:
            return status, ticks
    return status, ticks


def test_a_move_the_arm_stops_on_far_from_its_end_fails_at_once_and_the_arm_is_stopped() -> None:
    """Stress soft_cover 778 pressed an arm on a box for MAX_STEP_TICKS ticks on each try."""
    arm = _StuckArm((0.30, 0.10, 0.30))
    script = MotionScript(arm, [ToolMove((0.30, 0.20, 0.30), label="look down")])  # type: ignore[arg-type]
    status, ticks = _advance_until_done(script)
    assert status == Status.FAILURE and ticks <= BLOCKED_TICKS + 3 and arm.stops == 1
    assert script.error.startswith("step 'look down' blocked 10 cm short of its end: the arm stopped moving")


def test_a_move_the_arm_stops_on_next_to_its_end_is_done_and_the_next_step_runs() -> None:
    arm = _StuckArm((0.30, 0.19, 0.30))
    steps = [ToolMove((0.30, 0.20, 0.30), label="look down"), Pause(2)]
    status, ticks = _advance_until_done(MotionScript(arm, steps))  # type: ignore[arg-type]
    assert status == Status.SUCCESS and ticks <= BLOCKED_TICKS + 6 and arm.stops == 1


def test_move_home_lifts_first_then_goes_home() -> None:
    world = BoxWorld([])
    world.robot.pose[:3, 3] = (0.2, 0.2, 0.05)
    world.robot.target = world.robot.pose.copy()
    path = []
    skill = MoveHome("home", {"position": [0.0, 0.0, 0.45]})
    skill.setup(context=SkillContext(world))
    for _ in range(200):
        skill.tick_once()
        path.append(world.robot.pose[:3, 3].copy())
        if skill.status != Status.RUNNING:
            break
        world.step()
    assert skill.status == Status.SUCCESS
    assert np.allclose(world.robot.pose[:3, 3], (0.0, 0.0, 0.45))
    low = [p for p in path if p[2] < CARRY_HEIGHT - 1e-6]
    assert low and all(np.allclose(p[:2], (0.2, 0.2)) for p in low)  # straight up before moving across


def _holding(world: BoxWorld, box: Box) -> None:
    world.robot.held = box
    world.robot.opening = world.robot.opening_target = 0.05
    world.robot.pose[:3, 3] = box.center


def test_place_in_bin_succeeds_when_the_tag_reads_inside() -> None:
    item = _block("item", (0.0, 0.0), epc="b-1")
    world = BoxWorld([item], {"bin": BIN})
    _holding(world, item)
    skill = PlaceInBin("place", {"tag": "b-1", "place": "bin"})
    assert run_skill(skill, world) == Status.SUCCESS, skill.feedback_message
    assert BIN.contains(item.center)
    assert "inside 'bin'" in skill.feedback_message


def test_place_in_bin_names_unknown_places() -> None:
    world = BoxWorld([], {"bin": BIN})
    skill = PlaceInBin("place", {"tag": "b-1", "place": "crate"})
    assert run_skill(skill, world) == Status.FAILURE
    assert skill.feedback_message == "no place 'crate'; the work cell has: bin"


def test_set_aside_fails_when_nothing_is_held() -> None:
    world = BoxWorld([], {"set_aside": SET_ASIDE})
    world.robot.opening = world.robot.opening_target = 0.0
    skill = SetAside("aside", {})
    assert run_skill(skill, world) == Status.FAILURE
    assert "nothing is held" in skill.feedback_message


def test_set_aside_puts_the_item_in_the_set_aside_place() -> None:
    item = _block("cover", (0.1, 0.0))
    world = BoxWorld([item], {"set_aside": SET_ASIDE})
    _holding(world, item)
    assert run_skill(SetAside("aside", {}), world) == Status.SUCCESS
    assert np.linalg.norm(item.center[:2] - SET_ASIDE.center[:2]) < 0.05
    assert item.center[2] == pytest.approx(item.half[2])


def test_set_aside_looks_back_at_the_target_and_the_map_forgets_what_lay_on_it() -> None:
    from rfgrasp_bt.perception.workspace_map import WorkspaceMap

    target = _block("target", (0.1, 0.0), epc="t")
    item = _block("item", (0.1, 0.0), half=0.02, z0=0.05)  # lying on the target
    world = BoxWorld([target, item], {"set_aside": SET_ASIDE})
    ctx = SkillContext(world)
    world.robot.pose[:3, 3] = (0.1, 0.0, 0.42)
    workspace_map = ctx.resource("workspace_map", WorkspaceMap)
    workspace_map.integrate(ctx.capture())
    xy = target.center[:2]
    assert workspace_map.heightmaps().highest_along(xy, xy, 0.005) == pytest.approx(item.top, abs=0.005)
    _holding(world, item)
    skill = SetAside("aside", {"away_from": TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4)})
    skill.setup(context=ctx)
    assert tick_until_done(skill, world) == Status.SUCCESS, skill.feedback_message
    assert np.linalg.norm(item.center[:2] - SET_ASIDE.center[:2]) < 0.05
    np.testing.assert_allclose(world.robot.pose[:3, 3], (0.1, 0.0, LOOK_BACK_HEIGHT), atol=1e-6)
    assert workspace_map.heightmaps().highest_along(xy, xy, 0.005) == pytest.approx(target.top, abs=0.005)


def test_set_aside_without_a_place_goes_far_from_the_target() -> None:
    spot = set_aside_spot({}, "set_aside", np.array([0.1, 0.3, 0.0]), 0)
    assert spot[1] < -0.4


def test_top_surface_grasp_finds_the_item_on_top_and_turns_across_it() -> None:
    target = _block("target", (0.1, 0.0), epc="t")
    cover = Box("cover", np.array([0.1, 0.0, 0.06]), np.array([0.10, 0.01, 0.01]))  # a fold, 2 cm wide
    world = BoxWorld([target, cover])
    world.robot.pose[:3, 3] = (0.1, 0.0, 0.42)
    grasp = find_top_surface_grasp(world.camera.capture(), target.center, 0.08)
    assert grasp is not None
    assert grasp.position[2] == pytest.approx(cover.top, abs=0.005)
    jaw_axis = np.array([np.cos(grasp.yaw), np.sin(grasp.yaw)])  # tool x of top_down_pose
    assert abs(jaw_axis[1]) > 0.95  # closes across the cover's short (y) side


def test_remove_cover_sets_the_cover_aside_and_leaves_the_target() -> None:
    target = _block("target", (0.1, 0.0), epc="t")
    cover = Box("cover", np.array([0.1, 0.0, 0.06]), np.array([0.10, 0.01, 0.01]))
    world = BoxWorld([target, cover], {"set_aside": SET_ASIDE})
    estimate = TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4)
    client = blackboard()
    client.set("estimate", estimate)
    skill = RemoveCover("remove", {"target": BlackboardRef("/estimate")})
    assert run_skill(skill, world) == Status.SUCCESS, skill.feedback_message
    assert np.linalg.norm(cover.center[:2] - SET_ASIDE.center[:2]) < 0.05
    assert np.allclose(target.center, (0.1, 0.0, 0.025))
    np.testing.assert_allclose(world.robot.pose[:3, 3], (0.1, 0.0, LOOK_BACK_HEIGHT), atol=1e-6), "looked back"


def test_in_real_time_remove_cover_looks_for_what_to_pinch_in_the_worker() -> None:
    """The search takes a few hundred milliseconds: in a real-time run the tree ticks on meanwhile."""
    from concurrent.futures import ThreadPoolExecutor

    target = _block("target", (0.1, 0.0), epc="t")
    cover = Box("cover", np.array([0.1, 0.0, 0.06]), np.array([0.10, 0.01, 0.01]))
    world = BoxWorld([target, cover], {"set_aside": SET_ASIDE})
    blackboard().set("estimate", TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4))
    skill = RemoveCover("remove", {"target": BlackboardRef("/estimate")})
    feedback = []
    with ThreadPoolExecutor(1) as worker:
        skill.setup(context=SkillContext(world, resources={OFFLOAD: worker}))
        for _ in range(2000):
            skill.tick_once()
            feedback.append(skill.feedback_message)
            if skill.status != Status.RUNNING:
                break
            world.step()
            time.sleep(0.001)  # the fake world steps at once: give the worker the wall-clock time ticks take
    assert skill.status == Status.SUCCESS, skill.feedback_message
    assert "looking for what to pinch (in the worker)" in feedback
    assert np.linalg.norm(cover.center[:2] - SET_ASIDE.center[:2]) < 0.05


def _fold_pinch(monkeypatch: pytest.MonkeyPatch, hangs: bool) -> tuple[RemoveCover, Box]:
    """A cover pinched by a thin fold: the jaws read 0.7 mm apart, empty to the opening; the camera sees it hang
    (``hangs``) or not."""
    target = _block("target", (0.1, 0.0), epc="t")
    cover = Box("cover", np.array([0.1, 0.0, 0.06]), np.array([0.10, 0.01, 0.01]))
    world = BoxWorld([target, cover], {"set_aside": SET_ASIDE})
    opening = world.robot.gripper_opening
    monkeypatch.setattr(world.robot, "gripper_opening", lambda: 0.0007 if world.robot.held is cover else opening())
    if hangs:
        seen = world.robot
        monkeypatch.setattr("rfgrasp_bt.perception.hanging.something_hangs", lambda *_: seen.held is cover)
    blackboard().set("estimate", TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4))
    skill = RemoveCover("remove", {"target": BlackboardRef("/estimate")})
    run_skill(skill, world)
    return skill, cover


def test_a_cover_held_by_a_fold_the_jaws_read_as_empty_is_seen_hanging_and_set_aside(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    skill, cover = _fold_pinch(monkeypatch, hangs=True)
    assert skill.status == Status.SUCCESS, skill.feedback_message
    assert (
        skill.feedback_message
        == "cover removed and set aside (held by a fold: the jaws read empty, the camera saw it hang)"
    )
    assert np.linalg.norm(cover.center[:2] - SET_ASIDE.center[:2]) < 0.05, "carried there with no slip check"


def test_jaws_that_read_empty_with_nothing_seen_hanging_missed_the_cover(monkeypatch: pytest.MonkeyPatch) -> None:
    skill, _ = _fold_pinch(monkeypatch, hangs=False)  # the fake camera sees the held box's top, above the jaws
    assert skill.status == Status.FAILURE
    assert skill.feedback_message.endswith("the top surface was missed")


def test_remove_cover_fails_when_it_lifted_the_target_itself() -> None:
    target = _block("target", (0.1, 0.0), epc="t")
    world = BoxWorld([target], {"set_aside": SET_ASIDE})
    blackboard().set("estimate", TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4))
    skill = RemoveCover("remove", {"target": BlackboardRef("/estimate")})
    assert run_skill(skill, world) == Status.FAILURE
    assert skill.feedback_message == "the grasped item is the target 't' itself, not a cover"
    assert py_trees.blackboard.Blackboard.get("/cover_lifted_target") is True
    assert world.robot.held is target
    assert run_skill(TagInGripper("held", {"tag": "t"}), world) == Status.SUCCESS


def test_a_target_that_came_up_in_the_cover_goes_down_with_it_on_free_table_nearby() -> None:
    """Stress soft_cover seed 917: the jaws held the cover by a fold 4.7 mm thick and the target hung in it, 15 cm
    up; the tree took that for the target in the jaws and ended. Jaws that narrow hold no item: both go down on free
    table nearby (not to the set-aside place, which may lie off the table, where no retrieval follows)."""
    target = _block("target", (0.1, 0.0), epc="t")
    cover = Box("cover", np.array([0.1, 0.0, 0.06]), np.array([0.10, 0.005, 0.01]))  # the jaws close to 10 mm
    world = BoxWorld([target, cover], {"set_aside": SET_ASIDE})
    true_reads = world.rfid.locate

    def locate(epc: str) -> TagEstimate | None:
        """With the cover in the jaws the tag reads 3 cm under the tool: it came up in the cover."""
        if world.robot.held is cover:
            return TagEstimate(epc, world.robot.pose[:3, 3] - (0.0, 0.0, 0.03), np.eye(3) * 1e-4, antennas_used=4)
        return true_reads(epc)

    world.rfid.locate = locate  # type: ignore[method-assign]
    blackboard().set("estimate", TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4))
    skill = RemoveCover("remove", {"target": BlackboardRef("/estimate")})
    assert run_skill(skill, world) == Status.SUCCESS, skill.feedback_message
    assert skill.feedback_message.startswith("cover removed and set aside nearby with the target in it")
    assert py_trees.blackboard.Blackboard.get("/cover_lifted_target") is False
    assert world.robot.held is None
    assert np.linalg.norm(cover.center[:2] - target.center[:2]) >= 0.16, "off where it came from"
    assert np.linalg.norm(cover.center[:2] - SET_ASIDE.center[:2]) > 0.2, "not at the set-aside place"
    (x_low, x_high), (y_low, y_high) = WORKSPACE.x_range, WORKSPACE.y_range
    assert x_low <= cover.center[0] <= x_high and y_low <= cover.center[1] <= y_high, "on the table"


def _cover_slips_in_the_carry(away: float) -> RemoveCover:
    """remove_cover on a cover over the target whose jaws lose it in the carry, once the tool is ``away`` (m, xy)
    from the target."""
    target = _block("target", (0.1, 0.0), epc="t")
    cover = Box("cover", np.array([0.1, 0.0, 0.06]), np.array([0.10, 0.01, 0.01]))
    world = BoxWorld([target, cover], {"set_aside": SET_ASIDE})
    blackboard().set("estimate", TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4))
    skill = RemoveCover("remove", {"target": BlackboardRef("/estimate")})
    skill.setup(context=SkillContext(world))
    for _ in range(2000):
        skill.tick_once()
        if skill.status != Status.RUNNING:
            break
        tool_away = float(np.linalg.norm(world.robot.pose[:2, 3] - target.center[:2]))
        if world.robot.held is cover and skill.feedback_message == "set aside: carry" and tool_away >= away:
            world.robot.held, world.robot.opening, world.robot.opening_target = None, 0.0, 0.0  # the jaws lose it
            world.drop(cover)
        world.step()
    return skill


def test_a_cover_that_slips_out_in_the_carry_far_from_the_target_is_off_it() -> None:
    """Stress soft_cover seed 829: the cover slipped out on the way to the set-aside place; the next cover try found
    nothing on the target to pinch, and the tries left went to drags."""
    skill = _cover_slips_in_the_carry(0.3)
    assert skill.status == Status.SUCCESS, skill.feedback_message
    removed = r"cover removed: it slipped out of the jaws while being carried, 0\.3\d m from the target"
    assert re.fullmatch(removed, skill.feedback_message)


def test_a_cover_that_slips_out_in_the_carry_near_the_target_fails_the_try() -> None:
    skill = _cover_slips_in_the_carry(0.1)
    assert skill.status == Status.FAILURE
    assert skill.feedback_message == "set aside: the held item slipped out of the jaws during 'carry'"


def _fold_thins_in_the_carry(monkeypatch: pytest.MonkeyPatch, skill: RemoveCover | SetAside, world: BoxWorld) -> None:
    """Run ``skill`` while the jaws, still holding, read 2.9 mm apart once the tool is 10 cm from (0.1, 0), where
    the item was lifted (a thin fold or edge in the jaws); the wrist camera sees what the jaws hold hang below them."""
    opening = world.robot.gripper_opening

    def thinned() -> float:
        away = float(np.linalg.norm(world.robot.pose[:2, 3] - (0.1, 0.0)))
        return 0.0029 if world.robot.held is not None and away >= 0.1 else opening()

    monkeypatch.setattr(world.robot, "gripper_opening", thinned)
    monkeypatch.setattr("rfgrasp_bt.perception.hanging.something_hangs", lambda *_: world.robot.held is not None)
    run_skill(skill, world)


def test_a_cover_whose_fold_thins_in_the_carry_and_still_hangs_is_carried_on(monkeypatch: pytest.MonkeyPatch) -> None:
    """Stress soft_cover 1153: a pinched fold thinned from 4 to 2.9 mm in the carry; the skill failed with the cover
    in the jaws, and every grasp after it was refused with the cover hanging under the camera."""
    target = _block("target", (0.1, 0.0), epc="t")
    cover = Box("cover", np.array([0.1, 0.0, 0.06]), np.array([0.10, 0.01, 0.01]))
    world = BoxWorld([target, cover], {"set_aside": SET_ASIDE})
    blackboard().set("estimate", TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4))
    skill = RemoveCover("remove", {"target": BlackboardRef("/estimate")})
    _fold_thins_in_the_carry(monkeypatch, skill, world)
    assert skill.status == Status.SUCCESS, skill.feedback_message
    assert world.robot.held is None
    assert np.linalg.norm(cover.center[:2] - SET_ASIDE.center[:2]) < 0.05, "carried on to the set-aside place"


def test_an_item_whose_edge_thins_in_the_jaws_and_still_hangs_is_set_aside(monkeypatch: pytest.MonkeyPatch) -> None:
    """An item held by its edge that reads as slipped on the way while it still hangs in the jaws."""
    item = _block("item", (0.1, 0.0), epc="b-1")
    world = BoxWorld([item], {"set_aside": SET_ASIDE})
    _holding(world, item)
    skill = SetAside("aside", {})
    _fold_thins_in_the_carry(monkeypatch, skill, world)
    assert skill.status == Status.SUCCESS, skill.feedback_message
    assert world.robot.held is None
    assert np.linalg.norm(item.center[:2] - SET_ASIDE.center[:2]) < 0.05


def test_jaws_that_read_empty_in_a_carry_with_nothing_seen_hanging_fail_it(monkeypatch: pytest.MonkeyPatch) -> None:
    item = _block("item", (0.1, 0.0), epc="b-1")
    world = BoxWorld([item], {"set_aside": SET_ASIDE})
    _holding(world, item)
    monkeypatch.setattr("rfgrasp_bt.perception.hanging.something_hangs", lambda *_: False)
    skill = SetAside("aside", {})
    skill.setup(context=SkillContext(world))
    for _ in range(15):
        skill.tick_once()
        world.step()
    world.robot.held, world.robot.opening, world.robot.opening_target = None, 0.0, 0.0  # the jaws lose it
    world.drop(item)
    skill.tick_once()
    assert skill.status == Status.FAILURE
    assert skill.feedback_message.startswith("the held item slipped out of the jaws during '")


def test_remove_cover_that_fails_otherwise_does_not_say_it_lifted_the_target() -> None:
    target = _block("target", (0.1, 0.0), epc="t")
    world = BoxWorld([target], {"set_aside": SET_ASIDE})
    world.robot.reachable = False
    blackboard().set("estimate", TagEstimate("t", target.center.copy(), np.eye(3) * 1e-4))
    skill = RemoveCover("remove", {"target": BlackboardRef("/estimate")})
    assert run_skill(skill, world) == Status.FAILURE
    assert py_trees.blackboard.Blackboard.get("/cover_lifted_target") is False


def test_tags_in_place_takes_a_fix_below_the_bin_floor_as_inside() -> None:
    """Stress suite, sorting seed 5: the item lay in the bin, its final fix read 9 cm below the floor."""
    inside = _block("in", (0.2, -0.45), z0=0.05, epc="b-1")
    world = BoxWorld([inside], {"bin": BIN})
    world.rfid.bias = np.array([0.0, 0.0, -0.12])
    assert run_skill(TagsInPlace("all", {"tags": ["b-1"], "place": "bin"}), world) == Status.SUCCESS
    skill = TagsInPlace("all", {"tags": ["b-1"], "place": "bin", "on_table": False})
    assert run_skill(skill, world) == Status.FAILURE
    world.rfid.bias = np.array([0.15, 0.0, 0.0])  # beside the bin: outside, whatever its height
    skill = TagsInPlace("all", {"tags": ["b-1"], "place": "bin"})
    assert run_skill(skill, world) == Status.FAILURE
    assert skill.feedback_message.startswith("not in 'bin': b-1 at (")


def test_tag_in_gripper_needs_the_tag_to_have_risen_when_told_where_it_was() -> None:
    """A multipath fix 15 cm above a tag lying on the table, next to a tool that lifted nothing (stress
    suite, soft_cover seed 0): the estimate alone says "held"; the rise since the start says no."""
    target = _block("target", (0.1, 0.0), epc="t")
    world = BoxWorld([target])
    world.rfid.bias = np.array([0.0, 0.0, 0.15])
    world.robot.pose[:3, 3] = world.robot.target[:3, 3] = (0.1, 0.0, 0.25)
    before = world.rfid.locate("t")
    assert run_skill(TagInGripper("held", {"tag": "t"}), world) == Status.SUCCESS
    skill = TagInGripper("held", {"tag": "t", "before": before})
    assert run_skill(skill, world) == Status.FAILURE
    assert skill.feedback_message.startswith("'t' not in the gripper: 8 cm from the tool, risen ")


def test_tag_in_gripper_confirms_a_lifted_tag_that_rose() -> None:
    target = _block("target", (0.1, 0.0), epc="t")
    world = BoxWorld([target])
    before = world.rfid.locate("t")
    world.robot.held = target  # the fake carries a held box at the tool
    world.robot.pose[:3, 3] = world.robot.target[:3, 3] = (0.1, 0.0, 0.25)
    skill = TagInGripper("held", {"tag": "t", "before": before})
    assert run_skill(skill, world) == Status.SUCCESS
    assert skill.feedback_message.startswith("'t' in the gripper: ") and "risen 22 cm" in skill.feedback_message


def test_an_uncertain_estimate_does_not_confirm_a_hold() -> None:
    """Spread makes a confirmation harder, not easier: 19 cm from the tool is out of a 12 cm reach
    however wide the estimate (the old test added three standard deviations to the reach)."""
    estimate = TagEstimate("t", np.array([0.0, 0.0, 0.18]), np.eye(3) * 0.025**2)
    assert not tag_follows_tool(estimate, np.array([0.0, 0.19, 0.18]), reach=0.12, min_lift=0.08)
    assert tag_follows_tool(estimate, np.array([0.0, 0.10, 0.18]), reach=0.12, min_lift=0.08)


def test_tags_in_place_names_the_tags_outside() -> None:
    inside = _block("in", (0.2, -0.45), z0=0.05, epc="b-1")
    outside = _block("out", (0.0, 0.0), epc="b-2")
    world = BoxWorld([inside, outside], {"bin": BIN})
    skill = TagsInPlace("all", {"tags": ["b-1", "b-2"], "place": "bin"})
    assert run_skill(skill, world) == Status.FAILURE
    assert skill.feedback_message.startswith("not in 'bin': b-2 at (")
    assert "b-1" not in skill.feedback_message
    world.boxes.remove(outside)
    skill = TagsInPlace("all", {"tags": ["b-1"], "place": "bin"})
    assert run_skill(skill, world) == Status.SUCCESS


def test_tag_in_place_checks_one_tag() -> None:
    inside = _block("in", (0.2, -0.45), z0=0.05, epc="b-1")
    outside = _block("out", (0.0, 0.0), epc="b-2")
    world = BoxWorld([inside, outside], {"bin": BIN})
    assert run_skill(TagInPlace("in", {"tag": "b-1", "place": "bin"}), world) == Status.SUCCESS
    skill = TagInPlace("out", {"tag": "b-2", "place": "bin"})
    assert run_skill(skill, world) == Status.FAILURE
    assert skill.feedback_message.startswith("not in 'bin': b-2 at (")


def test_the_sorting_tree_does_not_retrieve_an_item_that_reads_in_the_bin() -> None:
    """Stress sorting seed 460: an item released on the others read above the rim, then fell in; the tree's
    retry grasped into the bin nine times. An item that reads inside is not retrieved again."""
    from rfgrasp_bt.runtime import RunLimits, run_tree

    placed = _block("placed", (0.2, -0.45), z0=0.05, epc="b-1", attributes={"category": "fragile"})
    world = BoxWorld([placed], {"bin": BIN})
    ran: set[str] = set()

    def note_leaves(root: py_trees.behaviour.Behaviour, tick: int) -> None:
        ran.update(node.name for node in root.iterate() if node.status != Status.INVALID and not node.children)

    tree = project_path("trees/prioritized_sorting.yaml")
    result = run_tree(tree, world, limits=RunLimits(max_ticks=400), on_tick=note_leaves)
    assert result.status == "SUCCESS"
    assert ran == {"select_targets", "tag_in_place", "tags_in_place"}


def test_the_soft_cover_tree_sets_the_cover_aside_when_the_target_did_not_come_up_with_it() -> None:
    """Stress soft_cover seed 863: the reads on the lift put the target in the jaws, the reads after on the table;
    the next try opened the jaws over the target and dropped the cover on it, crumpled, and every grasp after was
    refused. What the jaws hold then is the cover: it goes to the set-aside place before the next try."""
    from rfgrasp_bt.runtime import RunLimits, run_tree

    target = _block("target", (0.1, 0.0), epc="E200-0000-0001")
    cover = Box("cover", np.array([0.1, 0.0, 0.06]), np.array([0.10, 0.01, 0.01]))
    world = BoxWorld([target, cover], {"set_aside": SET_ASIDE})
    true_reads, misled = world.rfid.locate, [0]

    def locate(epc: str) -> TagEstimate | None:
        """The first five reads with the cover in the jaws put the tag 3 cm under the tool (remove_cover's check)."""
        if world.robot.held is cover and misled[0] < 5:
            misled[0] += 1
            return TagEstimate(epc, world.robot.pose[:3, 3] - (0.0, 0.0, 0.03), np.eye(3) * 1e-4, antennas_used=4)
        return true_reads(epc)

    world.rfid.locate = locate  # type: ignore[method-assign]
    ended: list[tuple[str, str]] = []
    last: dict[int, Status] = {}

    def note_leaves(root: py_trees.behaviour.Behaviour, tick: int) -> None:
        for node in (node for node in root.iterate() if not node.children):
            if node.status in (Status.SUCCESS, Status.FAILURE) and last.get(id(node)) != node.status:
                ended.append((node.name, node.status.value))
            last[id(node)] = node.status

    result = run_tree(
        project_path("trees/soft_cover.yaml"), world, limits=RunLimits(max_ticks=3000), on_tick=note_leaves
    )
    assert result.status == "SUCCESS"
    assert ended[2:6] == [
        ("remove_cover", "FAILURE"),
        ("condition", "SUCCESS"),
        ("tag_in_gripper", "FAILURE"),
        ("set_aside", "SUCCESS"),
    ]
    assert np.linalg.norm(cover.center[:2] - SET_ASIDE.center[:2]) < 0.05, "the cover went to the set-aside place"
    assert world.robot.held is target


def _two_ridges() -> tuple[BoxWorld, Box, list[Box]]:
    """Two cover ridges 8 cm apart on a plate over the target, seen from above."""
    target = _block("target", (0.1, 0.0), epc="t")
    plate = Box("plate", np.array([0.1, 0.0, 0.052]), np.array([0.12, 0.10, 0.002]))
    ridges = [
        Box(f"ridge{i}", np.array([0.1 + dx, 0.0, 0.066]), np.array([0.006, 0.07, 0.012]))
        for i, dx in enumerate((-0.04, 0.04))
    ]
    world = BoxWorld([target, plate, *ridges])
    world.robot.pose[:3, 3] = (0.1, 0.0, 0.42)
    return world, target, ridges


def test_top_surface_grasp_picks_one_of_two_ridges_not_the_gap_between() -> None:
    world, target, ridges = _two_ridges()
    grasp = find_top_surface_grasp(world.camera.capture(), target.center, 0.08)
    assert grasp is not None
    assert min(abs(grasp.position[0] - r.center[0]) for r in ridges) < 0.008
    assert abs(np.cos(grasp.yaw)) > 0.95  # jaws close along x, across the ridge


def test_top_surface_grasp_aims_away_from_where_a_grasp_missed() -> None:
    world, target, _ = _two_ridges()
    frame = world.camera.capture()
    first = find_top_surface_grasp(frame, target.center, 0.08)
    assert first is not None
    retry = find_top_surface_grasp(frame, target.center, 0.08, avoid=[first.position[:2]])
    assert retry is not None
    assert abs(retry.position[0] - first.position[0]) == pytest.approx(0.08, abs=0.01)  # the other ridge


def _maps(observed: bool = True) -> HeightMaps:
    shape = (400, 600)  # the workspace at 2 mm
    return HeightMaps(
        color=np.zeros((*shape, 3), np.uint8),
        height=np.zeros(shape, np.float32),
        observed=np.full(shape, observed),
        origin=np.array([-0.4, -0.6]),
        resolution=0.002,
    )


def test_nearby_spot_is_free_clear_of_the_target_and_close_to_the_tool() -> None:
    maps = _maps()
    target = np.array([0.2, 0.1, 0.02])
    # clutter all around the target's +y side
    r0, c0 = maps.world_to_pixel(np.array([0.0, 0.15]))
    maps.height[r0 : r0 + 200, c0 : c0 + 200] = 0.05
    tool = np.array([0.2, -0.1])
    spot = free_spot_near(maps, target, {"bin": BIN}, tool)
    assert spot is not None
    assert np.linalg.norm(spot[:2] - target[:2]) >= 0.16 - 1e-9
    r, c = maps.world_to_pixel(spot[:2])
    assert maps.height[r - 30 : r + 31, c - 30 : c + 31].max() == 0.0
    assert spot[1] < target[1]  # the free side, toward the tool


def test_nearby_spot_needs_the_table_to_have_been_seen() -> None:
    assert free_spot_near(_maps(observed=False), np.array([0.2, 0.1, 0.0]), {}, np.array([0.0, 0.0])) is None


def test_carries_go_straight_when_clear_and_round_the_base_when_not() -> None:
    base = np.array([-0.10, 0.0])
    assert len(carry_waypoints(np.array([0.3, 0.2]), np.array([0.3, -0.2]), base)) == 1
    start, goal = np.array([0.03, 0.19]), np.array([-0.27, -0.45])  # the straight line passes over the base
    route = carry_waypoints(start, goal, base)
    assert len(route) > 2 and np.allclose(route[-1], goal)
    dense = np.concatenate([np.linspace(a, b, 20) for a, b in zip([start, *route[:-1]], route, strict=True)], axis=0)
    assert all(np.linalg.norm(corner - base) >= MIN_CARRY_RADIUS - 1e-9 for corner in route[:-1])
    start_radius = float(np.linalg.norm(start - base))  # 0.23 m: it may start closer, but never gets closer
    assert np.linalg.norm(dense - base, axis=1).min() >= start_radius - 1e-6
    assert dense[:, 0].max() > 0.15, "round the front of the robot, over the table, the shorter way"


def test_a_carry_fails_as_soon_as_the_item_slips_out() -> None:
    item = _block("item", (0.0, 0.2), epc="b-1")
    world = BoxWorld([item], {"bin": BIN})
    _holding(world, item)
    skill = PlaceInBin("place", {"tag": "b-1", "place": "bin"})
    skill.setup(context=SkillContext(world))
    for _ in range(15):
        skill.tick_once()
        world.step()
    assert skill.status == Status.RUNNING
    world.robot.held, world.robot.opening, world.robot.opening_target = None, 0.0, 0.0  # the jaws lose it
    skill.tick_once()
    assert skill.status == Status.FAILURE
    assert skill.feedback_message.startswith("the held item slipped out of the jaws during '")


def test_a_carry_with_no_held_opening_checks_nothing_even_with_jaws_a_hair_below_zero() -> None:
    """Closed jaws read -1e-8 m in the simulator: ``held_opening`` 0 must still check nothing (stress multi_pile
    1180: a carry resumed with no slip check failed on it each tick and started again, for ever)."""
    world = BoxWorld([])
    world.robot.gripper_opening = lambda: -1e-8  # type: ignore[method-assign]
    steps = [ToolMove((0.2, -0.2, 0.3), label="carry"), ToolMove((0.2, -0.2, 0.2), label="release")]
    script = MotionScript(world.robot, steps, holding_until="release", held_opening=0.0)
    for _ in range(3 * MAX_STEP_TICKS):
        status = script.advance()
        if status != Status.RUNNING:
            break
        world.step()
    assert status == Status.SUCCESS, script.error


def _report(epc: str, xy: tuple[float, float], rotation: int) -> GraspReport:
    position = np.array([*xy, 0.02])
    decision = GraspDecision(rotation, 0, 0, 0.5, np.zeros((1, 1)), position, 0.0)
    return GraspReport("rf", epc, True, "lifted", decision, position, position + [0.0, 0.0, 0.15])


@pytest.mark.parametrize("when", ["in the carry", "before it starts"])
def test_the_grasp_that_lost_the_item_joins_the_tried_grasps(when: str) -> None:
    """A grasp that lifted the item but lost it on the way is remembered (``slipped``): the retry grasps it
    along other directions. Without a bound report nothing is remembered."""
    item = _block("item", (0.0, 0.2), epc="b-1")
    world = BoxWorld([item], {"bin": BIN})
    _holding(world, item)
    earlier = TriedGrasp(np.array([0.1, 0.1]), 3)
    Blackboard.set("/tried", {"b-1": [earlier]})
    ports = {"tag": "b-1", "place": "bin", "report": _report("b-1", (0.0, 0.2), 7), "tried": BlackboardRef("/tried")}
    skill = PlaceInBin("place", ports)
    context = SkillContext(world)
    if when == "before it starts":
        world.robot.held, world.robot.opening, world.robot.opening_target = None, 0.0, 0.0
    skill.setup(context=context)
    for _ in range(15 if when == "in the carry" else 1):
        skill.tick_once()
        world.step()
    if when == "in the carry":
        world.robot.held, world.robot.opening, world.robot.opening_target = None, 0.0, 0.0
        skill.tick_once()
    assert skill.status == Status.FAILURE
    first, slipped = Blackboard.get("/tried")["b-1"]
    assert first is earlier and slipped.slipped and slipped.rotation == 7
    assert np.allclose(slipped.xy, (0.0, 0.2))
    assert context.metrics.values["carry_slips"] == 1

    Blackboard.clear()
    _holding(world, item)
    unbound = PlaceInBin("place", {"tag": "b-1", "place": "bin", "tried": BlackboardRef("/tried")})
    world.robot.held, world.robot.opening, world.robot.opening_target = None, 0.0, 0.0
    assert run_skill(unbound, world) == Status.FAILURE
    assert not Blackboard.exists("/tried")


def test_fusing_reads_drops_a_multipath_read_and_widens_for_scatter() -> None:

    rng = np.random.default_rng(3)
    truth = np.array([0.2, 0.1, 0.03])
    covariance = np.diag([1e-4, 1e-4, 4e-4])
    reads = [TagEstimate("t", truth + rng.normal(0.0, 0.01, 3) * [1, 1, 2], covariance, 0.0, 6) for _ in range(5)]
    biased = TagEstimate("t", truth + np.array([0.12, -0.05, 0.0]), covariance, 0.0, 6)
    fused = fuse_reads([*reads[:2], biased, *reads[2:]])
    assert np.linalg.norm(fused.position[:2] - truth[:2]) < 0.015, "the multipath read does not drag the estimate"
    assert np.allclose(fused.position, fuse_reads(reads).position)
    scattered = [TagEstimate("t", truth + [0.03 * k, 0.0, 0.0], covariance, 0.0, 6) for k in (-1, 0, 1)]
    assert fuse_reads(scattered).covariance[0, 0] > covariance[0, 0] / 3, "reads that disagree widen the estimate"

"""Retries that learn: failed grasps are not repeated, and the jaw's half turn keeps the wrist camera clear."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import replace

import numpy as np
import pytest
import torch
from py_trees.blackboard import Blackboard
from py_trees.common import Status
from scipy.spatial import cKDTree
from ticking import tick_until_done

from rfgrasp_bt.grasping.clearance import (
    closes_on_item,
    feasibility,
    fingers_clear,
    jaws_span,
    palm_clears,
    pushed_grasp_clear,
)
from rfgrasp_bt.grasping.observation import rf_attention
from rfgrasp_bt.grasping.policy import GraspDecision, GraspPolicy, TriedGrasp, load_policy, suppress_tried
from rfgrasp_bt.interfaces import TagEstimate
from rfgrasp_bt.kinematics import GRIPPER, UR5E
from rfgrasp_bt.motion import GRIPPER_OPEN, GraspOutcome, GraspPrimitive, clearer_half_turn, top_down_pose
from rfgrasp_bt.motion.grasp import DESCENT_DEFLECTION_LIMIT, PHASE_TIMEOUTS, wrist_points
from rfgrasp_bt.perception.heightmap import HeightMaps
from rfgrasp_bt.skill import SkillContext
from rfgrasp_bt.skills.grasping import GRASP_REPORT, WRIST_CLEAR_Q_FRACTION, AttemptGrasp

torch.set_num_threads(1)

TARGET = "E200-TEST-RETRY"


def _scene_maps() -> HeightMaps:
    """A 0.3 m square table patch at 2 mm cells with a 5 x 3.5 x 4 cm green box at (0.2, 0.0)."""
    cells, resolution = 150, 0.002
    origin = np.array([0.05, -0.15])
    height = np.zeros((cells, cells), np.float32)
    color = np.full((cells, cells, 3), 120, np.uint8)
    rows, cols = np.indices((cells, cells))
    x, y = origin[0] + (rows + 0.5) * resolution, origin[1] + (cols + 0.5) * resolution
    box = (np.abs(x - 0.2) < 0.025) & (np.abs(y) < 0.0175)
    height[box] = 0.04
    color[box] = (30, 200, 40)
    return HeightMaps(color, height, np.ones((cells, cells), bool), origin, resolution)


def _tag() -> TagEstimate:
    return TagEstimate(TARGET, np.array([0.2, 0.0, 0.02]), np.diag([0.01**2, 0.01**2, 0.01**2]))


@pytest.mark.parametrize("kind", ["heuristic", "rf"])
def test_each_failed_grasp_is_not_chosen_again(kind: str) -> None:
    policy = GraspPolicy("heuristic") if kind == "heuristic" else load_policy("rf")
    attention = rf_attention(_scene_maps(), _tag())
    tried: list[TriedGrasp] = []
    seen: list[tuple[int, int, int]] = []
    for _ in range(5):
        decision = policy.decide(attention, tried=tried)
        key = (decision.rotation, decision.row, decision.col)
        assert key not in seen, f"grasp {key} repeated after it failed"
        seen.append(key)
        tried.append(TriedGrasp(decision.position[:2].copy(), decision.rotation))
    first = policy.decide(attention)
    assert (first.rotation, first.row, first.col) == seen[0], "without failures the decision is unchanged"
    again = [policy.decide(attention, tried=tried[:1]) for _ in range(2)]
    assert (again[0].rotation, again[0].row, again[0].col) == (again[1].rotation, again[1].row, again[1].col)


def test_a_grasp_that_slipped_rules_out_nearby_jaw_directions_over_the_item() -> None:
    """A grasp that lifted nothing is avoided at its spot and rotation (and one either side); one whose item
    slid out of the jaws in the carry rules out three rotations either side, over a wider patch."""
    maps = _scene_maps()
    attention = rf_attention(maps, _tag())
    q = np.ones((16, *attention.observation.height.shape), np.float32)
    q[0, 0, 0] = 0.0  # the maps' minimum, which suppressed cells are pulled towards
    rows, cols = np.indices(q.shape[1:])
    cells = attention.crop.pixel_to_world(np.stack([rows, cols], axis=-1))
    here = np.array([0.2, 0.0])
    two_cm = np.linalg.norm(cells - (here + [0.02, 0.0]), axis=-1).argmin()
    two_cm = np.unravel_index(two_cm, q.shape[1:])
    missed = suppress_tried(q, attention.crop, [TriedGrasp(here, 5)])
    slipped = suppress_tried(q, attention.crop, [TriedGrasp(here, 5, slipped=True)])
    centre = np.unravel_index(np.linalg.norm(cells - here, axis=-1).argmin(), q.shape[1:])
    assert [r for r in range(16) if missed[(r, *centre)] < 0.5] == [4, 5, 6]
    assert [r for r in range(16) if slipped[(r, *centre)] < 0.5] == [2, 3, 4, 5, 6, 7, 8]
    assert missed[(5, *two_cm)] > 0.5 > slipped[(5, *two_cm)], "2 cm away: only the slip's patch reaches"


@pytest.fixture()
def world() -> Iterator[object]:
    from rfgrasp_bt.sim.world import load_world

    scene = {
        "name": "grasp_retry_test",
        "targets": [TARGET],
        "objects": [
            {
                "name": "target",
                "shape": "box",
                "size": [0.05, 0.035, 0.04],
                "position": [0.2, 0.03],
                "color": "green",
                "tag": {"epc": TARGET},
            }
        ],
    }
    w = load_world(scene, seed=3)
    yield w
    w.close()


def test_a_retry_after_a_failed_grasp_aims_elsewhere(world: object) -> None:
    ctx = SkillContext(world)  # type: ignore[arg-type]
    read = world.rfid.locate(TARGET)  # type: ignore[attr-defined]
    assert read is not None
    empty_table = TagEstimate(TARGET, np.array([0.05, -0.15, 0.02]), read.covariance, read.time, read.antennas_used)
    decisions = []
    for attempt in range(2):
        skill = AttemptGrasp(f"grasp{attempt}", {"target": empty_table, "policy": "heuristic"})
        skill.setup(context=ctx)
        assert tick_until_done(skill, world) == Status.FAILURE
        decisions.append(Blackboard.get(f"/{GRASP_REPORT}").decision)
    assert len(Blackboard.get("/tried_grasps")[TARGET]) == 2, "the tried port remembers both failures"
    first, second = decisions
    assert (first.rotation, first.row, first.col) != (second.rotation, second.row, second.col)


def test_jaws_that_held_nothing_open_again(world: object) -> None:
    """A thin fold of a cover can keep the jaws under a millimetre apart, read as empty: they let go, or the cover
    hangs from them into every later view and grasp (stress soft_cover 1165)."""
    ctx = SkillContext(world)  # type: ignore[arg-type]
    read = world.rfid.locate(TARGET)  # type: ignore[attr-defined]
    assert read is not None
    empty_table = TagEstimate(TARGET, np.array([0.05, -0.15, 0.02]), read.covariance, read.time, read.antennas_used)
    skill = AttemptGrasp("grasp", {"target": empty_table, "policy": "heuristic"})
    skill.setup(context=ctx)
    assert tick_until_done(skill, world) == Status.FAILURE
    assert skill.feedback_message == "grasp failed: nothing held"
    for _ in range(20):
        world.step()  # type: ignore[attr-defined]
    assert world.robot.gripper_opening() == pytest.approx(GRIPPER_OPEN, abs=0.005)  # type: ignore[attr-defined]


def _nothing_clears(monkeypatch: pytest.MonkeyPatch, world: object, until_call: int | None = None) -> list[np.ndarray]:
    """Make every grasp check reject all candidates (up to the ``until_call``-th check, which accepts them all);
    returns the camera position at each check."""
    import rfgrasp_bt.skills.grasping as grasping_skills

    cameras: list[np.ndarray] = []

    def feasibility(
        heightmaps: HeightMaps,
        robot: object,
        obstacle_distance: object = None,
        wrist: bool = False,
        seen: HeightMaps | None = None,
        wrist_heightmaps: HeightMaps | None = None,
    ) -> object:
        if not wrist:  # each decision checks without the wrist first
            cameras.append(world.robot.camera_pose()[:3, 3].copy())  # type: ignore[attr-defined]
        passes = until_call is not None and len(cameras) >= until_call
        return lambda decision: passes

    monkeypatch.setattr(grasping_skills, "feasibility", feasibility)
    return cameras


def test_where_nothing_clears_the_map_the_arm_looks_down_over_the_target_and_decides_again(
    world: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    """What no frame saw counts as in the way (the gap beside a tall box): before refusing, the arm looks straight
    down over the target and decides on that frame."""
    cameras = _nothing_clears(monkeypatch, world, until_call=2)
    ctx = SkillContext(world)  # type: ignore[arg-type]
    target = world.rfid.locate(TARGET)  # type: ignore[attr-defined]
    skill = AttemptGrasp("grasp", {"target": target, "policy": "heuristic"})
    skill.setup(context=ctx)
    assert tick_until_done(skill, world) == Status.SUCCESS
    assert len(cameras) == 2, "the cautious map, then the cautious map with the look-down frame in it"
    first, second = cameras
    assert np.linalg.norm(second[:2] - target.position[:2]) < 0.1, "the second frame looks down over the target"
    assert second[2] > first[2] and second[2] > 0.45
    metrics = ctx.metrics.as_dict()
    assert metrics["grasp_look_downs"] == 1 and metrics["grasp_attempts"] == 1


def test_a_look_down_out_of_reach_still_ends_in_a_decision(world: object, monkeypatch: pytest.MonkeyPatch) -> None:
    """Stress multi_pile seed 139: the look down over a target near the base had no IK solution; the skill then
    decides on a frame from where the arm stopped instead of failing."""
    cameras = _nothing_clears(monkeypatch, world, until_call=2)
    ctx = SkillContext(world)  # type: ignore[arg-type]
    target = world.rfid.locate(TARGET)  # type: ignore[attr-defined]
    skill = AttemptGrasp("grasp", {"target": target, "policy": "heuristic", "look_height": 1.5})
    skill.setup(context=ctx)
    assert tick_until_done(skill, world) == Status.SUCCESS
    assert len(cameras) == 2
    metrics = ctx.metrics.as_dict()
    assert metrics["grasp_look_downs_failed"] == 1 and metrics["grasp_attempts"] == 1


def test_a_look_down_whose_move_the_map_blocks_is_not_taken(world: object, monkeypatch: pytest.MonkeyPatch) -> None:
    """Stress multi_pile seed 411: the joint move to the look-down view swept the forearm through a divider the map
    showed. Where the map blocks the move, the arm stays and the grasp is decided on what the camera saw."""
    import rfgrasp_bt.skills.grasping as grasping_skills

    cameras = _nothing_clears(monkeypatch, world, until_call=2)
    monkeypatch.setattr(grasping_skills, "joint_move_clear", lambda *args, **kwargs: False)
    ctx = SkillContext(world)  # type: ignore[arg-type]
    skill = AttemptGrasp("grasp", {"target": world.rfid.locate(TARGET), "policy": "heuristic"})  # type: ignore[attr-defined]
    skill.setup(context=ctx)
    assert tick_until_done(skill, world) == Status.SUCCESS
    assert len(cameras) == 2, "the cautious map, then what the camera saw, from where the arm stood"
    np.testing.assert_allclose(cameras[1], cameras[0], atol=1e-6)
    metrics = ctx.metrics.as_dict()
    assert metrics["grasp_look_downs_blocked"] == 1 and "grasp_look_downs" not in metrics


def test_where_no_grasp_clears_the_map_even_from_above_the_skill_fails_without_grasping(
    world: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Stress soft_cover seed 57: no candidate cleared the map beside a tall box, and the network's best was
    executed anyway, nine times, each descent stopped on the box. Here every check rejects every candidate
    (the cautious map, again after the look down, then the plain one): the skill fails without a grasp."""
    cameras = _nothing_clears(monkeypatch, world)
    ctx = SkillContext(world)  # type: ignore[arg-type]
    skill = AttemptGrasp("grasp", {"target": world.rfid.locate(TARGET), "policy": "heuristic"})  # type: ignore[attr-defined]
    skill.setup(context=ctx)
    assert tick_until_done(skill, world) == Status.FAILURE
    assert skill.feedback_message.startswith("no grasp among the network's best clears the map")
    assert len(cameras) == 3, "the cautious map, again after the look down, then what the camera saw"
    assert "grasp_attempts" not in ctx.metrics.as_dict()
    assert ctx.metrics.as_dict()["grasp_failures/refused"] == 1
    assert world.robot.tool_pose()[2, 3] > 0.4, "the arm stayed at the look-down view"  # type: ignore[attr-defined]


def _wrist_grazes(monkeypatch: pytest.MonkeyPatch, grazing: Callable[[GraspDecision, GraspDecision], bool]) -> list:
    """Every grasp clears the map below the wrist; ``grazing(best, decision)`` says whose wrist would not (``best``:
    the first decision checked, the network's best). Returns the decisions the last decision checked."""
    import rfgrasp_bt.skills.grasping as grasping_skills

    checked: list = []

    def feasibility(
        heightmaps: HeightMaps,
        robot: object,
        obstacle_distance: object = None,
        wrist: bool = False,
        seen: HeightMaps | None = None,
        wrist_heightmaps: HeightMaps | None = None,
    ) -> object:
        if not wrist:
            checked.clear()  # a new decision (after a look down): its own best first

        def check(decision: GraspDecision) -> bool:
            if not wrist:
                checked.append(("arm", decision))
                return True
            checked.append(("wrist", decision))
            return not grazing(checked[0][1], decision)

        return check

    monkeypatch.setattr(grasping_skills, "feasibility", feasibility)
    return checked


def _same(a: GraspDecision, b: GraspDecision) -> bool:
    return bool(np.allclose(a.position, b.position)) and math.isclose(a.yaw, b.yaw)


def test_where_no_good_grasp_keeps_the_wrist_off_the_map_the_best_grasp_is_taken_and_counted(
    world: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Paper M5N15/24: every grasp of a small item beside a tall box puts the wrist over the box's edge. The skill
    first looks down over the target (the box's top may be out of every frame so far: stress single_target 1186),
    then takes the network's best (its arm below the wrist clear) rather than refusing, and says so in its metrics."""
    seen = _wrist_grazes(monkeypatch, lambda best, decision: True)
    ctx = SkillContext(world)  # type: ignore[arg-type]
    skill = AttemptGrasp("grasp", {"target": world.rfid.locate(TARGET), "policy": "heuristic"})  # type: ignore[attr-defined]
    skill.setup(context=ctx)
    assert tick_until_done(skill, world) == Status.SUCCESS
    metrics = ctx.metrics.as_dict()
    assert metrics["grasp_wrist_over_edge"] == 1 and metrics["grasp_attempts"] == 1
    assert metrics["grasp_look_downs"] == 1, "one look down before the wrist passes over an edge, not one per check"
    best = seen[0][1]
    assert np.allclose(skill._decision.position, best.position), "the network's best"  # type: ignore[union-attr]


def test_after_a_grasp_with_the_wrist_over_an_edge_failed_the_next_keeps_the_wrist_clear_or_refuses(
    world: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Stress sorting seed 130: thirteen grasps in a row beside the same box, each with the wrist on its edge,
    each holding nothing. The first such grasp of a target is taken; once it failed, the tried port says so and
    the next attempt takes only grasps whose wrist clears (here none: it refuses without grasping)."""
    _wrist_grazes(monkeypatch, lambda best, decision: True)
    ctx = SkillContext(world)  # type: ignore[arg-type]
    read = world.rfid.locate(TARGET)  # type: ignore[attr-defined]
    empty_table = TagEstimate(TARGET, np.array([0.05, -0.15, 0.02]), read.covariance, read.time, read.antennas_used)
    first = AttemptGrasp("grasp0", {"target": empty_table, "policy": "heuristic"})
    first.setup(context=ctx)
    assert tick_until_done(first, world) == Status.FAILURE
    assert first.feedback_message.startswith("grasp failed")
    (tried,) = Blackboard.get("/tried_grasps")[TARGET]
    assert tried.wrist_over_edge
    second = AttemptGrasp("grasp1", {"target": empty_table, "policy": "heuristic", "look_height": 0.0})
    second.setup(context=ctx)
    assert tick_until_done(second, world) == Status.FAILURE
    assert second.feedback_message.startswith("no grasp among the network's best clears the map")
    metrics = ctx.metrics.as_dict()
    assert metrics["grasp_attempts"] == 1 and metrics["grasp_wrist_over_edge"] == 1


@pytest.mark.parametrize("fraction", [0.0, WRIST_CLEAR_Q_FRACTION])
def test_a_grasp_whose_wrist_clears_the_map_is_taken_over_the_best_only_if_the_network_values_it_nearly_as_much(
    world: object, monkeypatch: pytest.MonkeyPatch, fraction: float
) -> None:
    """Only the network's best would put the wrist over a box's edge. With no floor on Q the skill grasps at the
    next best; with the default floor it keeps the best here (the heuristic's Q map falls off steeply round
    its peak: the next candidates are worth far less)."""
    import rfgrasp_bt.skills.grasping as grasping_skills

    monkeypatch.setattr(grasping_skills, "WRIST_CLEAR_Q_FRACTION", fraction)
    seen = _wrist_grazes(monkeypatch, _same)
    ctx = SkillContext(world)  # type: ignore[arg-type]
    skill = AttemptGrasp("grasp", {"target": world.rfid.locate(TARGET), "policy": "heuristic"})  # type: ignore[attr-defined]
    skill.setup(context=ctx)
    assert tick_until_done(skill, world) == Status.SUCCESS
    best, taken = seen[0][1], skill._decision  # type: ignore[union-attr]
    assert taken is not None
    if fraction == 0.0:
        assert not _same(best, taken)
        assert "grasp_wrist_over_edge" not in ctx.metrics.as_dict()
    else:
        assert all(_same(best, d) for _, d in seen), "no other candidate was worth checking"
        assert _same(best, taken)
        assert ctx.metrics.as_dict()["grasp_wrist_over_edge"] == 1


def test_without_a_look_down_the_skill_refuses_at_once_and_the_arm_stays(
    world: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    cameras = _nothing_clears(monkeypatch, world)
    ctx = SkillContext(world)  # type: ignore[arg-type]
    target = world.rfid.locate(TARGET)  # type: ignore[attr-defined]
    skill = AttemptGrasp("grasp", {"target": target, "policy": "heuristic", "look_height": 0.0})
    skill.setup(context=ctx)
    start = world.robot.tool_pose()[:3, 3].copy()  # type: ignore[attr-defined]
    assert tick_until_done(skill, world) == Status.FAILURE
    assert len(cameras) == 2, "the cautious map, then what the camera saw"
    assert "grasp_look_downs" not in ctx.metrics.as_dict()
    assert np.allclose(world.robot.tool_pose()[:3, 3], start, atol=0.005), "the arm did not move"  # type: ignore[attr-defined]


class _ToolAt:
    """Just enough of a robot for the primitive's constructor: the tool's current pose, the joints it stands at."""

    def __init__(self, yaw: float) -> None:
        self._pose = top_down_pose(np.array([0.3, 0.0, 0.3]), yaw)

    def tool_pose(self) -> np.ndarray:
        return self._pose

    def joint_positions(self) -> np.ndarray:
        return np.zeros(UR5E.dof)


def _wall_distance(side: float) -> object:
    """Obstacle distance to a tall wall of points 6 cm to one side (``side`` = +1 or -1) of the grasp in y."""
    xs, zs = np.meshgrid(np.arange(0.1, 0.3, 0.01), np.arange(0.0, 0.25, 0.01))
    wall = np.stack([xs.ravel(), np.full(xs.size, 0.06 * side), zs.ravel()], axis=1)
    tree = cKDTree(wall)
    return lambda points: tree.query(np.atleast_2d(points))[0]


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_half_turn_keeps_the_camera_away_from_an_obstacle(side: float) -> None:
    grasp = np.array([0.2, 0.0, 0.02])
    distance = _wall_distance(side)
    for yaw in (0.0, math.radians(75.0), math.radians(-100.0)):
        chosen = clearer_half_turn(grasp, yaw, distance)
        other = chosen + math.pi
        camera_chosen = float(distance(wrist_points(grasp, chosen, UR5E)[-1:])[0])
        camera_other = float(distance(wrist_points(grasp, other, UR5E)[-1:])[0])
        assert camera_chosen > camera_other, (yaw, camera_chosen, camera_other)
    primitive = GraspPrimitive(_ToolAt(0.0), grasp, 0.0, 0.01, clearance=distance)  # type: ignore[arg-type]
    camera = wrist_points(grasp, primitive.yaw, UR5E)[-1]
    assert np.sign(camera[1]) == -side, "the camera ends up on the side away from the wall"


def test_without_obstacles_the_half_turn_nearest_the_wrist_is_kept() -> None:
    grasp = np.array([0.2, 0.0, 0.02])
    far = lambda points: np.full(len(np.atleast_2d(points)), np.inf)  # noqa: E731
    primitive = GraspPrimitive(_ToolAt(0.1), grasp, 0.0, 0.01, clearance=far)  # type: ignore[arg-type]
    assert math.cos(primitive.yaw) == pytest.approx(1.0), "the same tool pose as yaw 0, not its half turn"


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_primitive_keeps_to_the_half_turn_the_check_cleared(side: float) -> None:
    """Stress single_target seed 483: the check cleared one half turn (the other's camera over a box whose top the
    height map showed and no voxel did); the primitive took the other, whose camera was farther from any voxel, and
    the camera struck the box."""
    grasp = np.array([0.2, 0.0, 0.02])
    distance = _wall_distance(side)
    free = GraspPrimitive(_ToolAt(0.0), grasp, 0.0, 0.01, clearance=distance)  # type: ignore[arg-type]
    other = free.yaw + math.pi  # the half turn whose camera is nearer the wall
    kept = GraspPrimitive(
        _ToolAt(0.0),  # type: ignore[arg-type]
        grasp,
        0.0,
        0.01,
        clearance=distance,
        half_turns=(other % (2 * math.pi),),
    )
    assert math.cos(kept.yaw - other) == pytest.approx(1.0), "the half turn the check cleared, not the other"


class _RecordingRobot(_ToolAt):
    """Moves instantly to every commanded pose and records them (a kinematic double)."""

    def __init__(self, start: np.ndarray) -> None:
        self._pose = top_down_pose(start, 0.0)
        self.commands: list[tuple[np.ndarray, bool]] = []
        self.gripper_commands: list[float] = []

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        self.commands.append((pose[:3, 3].copy(), linear))
        self._pose = np.array(pose)
        return True

    def solve_ik(self, pose: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray:
        """One IK branch everywhere: the joints are the pose's position and yaw."""
        return _pose_joints(pose)

    def joint_positions(self) -> np.ndarray:
        return _pose_joints(self._pose)

    def command_gripper(self, opening: float) -> None:
        self.opening = opening
        self.gripper_commands.append(opening)

    def gripper_opening(self) -> float:
        return 0.02

    def motion_done(self) -> bool:
        return True

    def stop(self) -> None:
        """Nothing moves after a command."""


def _pose_joints(pose: np.ndarray, branch: float = 0.0) -> np.ndarray:
    """A kinematic double's joints for a top-down pose: its branch, position and yaw."""
    return np.array([branch, *pose[:3, 3], math.atan2(pose[1, 0], pose[0, 0]), 0.0])


def _outcome(primitive: GraspPrimitive, max_ticks: int = 1000) -> GraspOutcome:
    """Tick the primitive until it finishes: what it did."""
    for _ in range(max_ticks):
        if not primitive.tick():
            break
    assert primitive.outcome is not None, f"still running after {max_ticks} ticks"
    return primitive.outcome


def _run_to_the_end(primitive: GraspPrimitive, max_ticks: int = 1000) -> None:
    """Tick the primitive until it finishes; it must hold something (the double's jaws stay apart)."""
    assert _outcome(primitive, max_ticks).holding


def test_the_grasp_rises_and_crosses_above_the_obstacles_before_descending() -> None:
    robot = _RecordingRobot(np.array([0.05, 0.07, 0.18]))  # low, beside a 22 cm box
    grasp = np.array([0.22, 0.16, 0.02])
    _run_to_the_end(GraspPrimitive(robot, grasp, 0.0, 0.05, transit_height=0.28))  # type: ignore[arg-type]
    rise, approach, descend, lift = (position for position, _ in robot.commands)
    assert all(linear for _, linear in robot.commands), "straight lines, no joint-space sweep"
    np.testing.assert_allclose(rise, [0.05, 0.07, 0.28], atol=1e-9)
    np.testing.assert_allclose(approach, [0.22, 0.16, 0.28], atol=1e-9)
    np.testing.assert_allclose(descend, grasp, atol=1e-9)
    assert lift[2] == pytest.approx(grasp[2] + 0.15)


def test_without_obstacles_the_grasp_approaches_at_its_usual_height() -> None:
    robot = _RecordingRobot(np.array([0.05, 0.0, 0.45]))
    _run_to_the_end(GraspPrimitive(robot, np.array([0.2, 0.0, 0.02]), 0.0, 0.05))  # type: ignore[arg-type]
    rise, approach = robot.commands[0][0], robot.commands[1][0]
    assert rise[2] == pytest.approx(0.45), "already high enough: no rise"
    assert approach[2] == pytest.approx(0.02 + 0.12)


class _NoStraightDescent(_RecordingRobot):
    """A wrist near its limit: no straight line down to the grasp, but the grasp pose itself has IK."""

    def __init__(self, start: np.ndarray, joint_step: float) -> None:
        super().__init__(start)
        self.joint_step = joint_step
        self.joints = np.zeros(6)
        self.joint_commands: list[np.ndarray] = []

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        if linear and pose[2, 3] < 0.05:
            return False
        return super().command_tool_pose(pose, linear)

    def solve_ik(self, pose: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray:
        """The grasp pose's joints lie ``joint_step`` from the arm's; every pose higher up on the arm's own."""
        self._solved_pose = np.array(pose)
        return self.joints + (self.joint_step if pose[2, 3] < 0.05 else 0.0)

    def joint_positions(self) -> np.ndarray:
        return self.joints

    def command_joints(self, q: np.ndarray) -> None:
        """A joint move ends at the pose last solved for."""
        self.joint_commands.append(np.array(q))
        self._pose = self._solved_pose


class _FoldedBranch(_RecordingRobot):
    """An arm folded back over its base: its branch (0) reaches 10 cm and higher, the other (2 rad away) all poses.

    Straight lines keep the branch the arm is on, as a real arm's do.
    """

    OTHER = 2.0

    def __init__(self, start: np.ndarray) -> None:
        super().__init__(start)
        self.branch = 0.0
        self.joint_commands: list[np.ndarray] = []

    def _solutions(self, pose: np.ndarray) -> list[np.ndarray]:
        branches = [0.0, self.OTHER] if pose[2, 3] >= 0.1 else [self.OTHER]
        return [_pose_joints(pose, b) for b in branches]

    def solve_ik(self, pose: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray:
        seed = self.joint_positions() if seed is None else seed
        return min(self._solutions(pose), key=lambda q: float(np.max(np.abs(q - seed))))

    def joint_positions(self) -> np.ndarray:
        return _pose_joints(self._pose, self.branch)

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        if linear and not any(q[0] == self.branch for q in self._solutions(pose)):
            return False
        return super().command_tool_pose(pose, linear)

    def command_joints(self, q: np.ndarray) -> None:
        self.joint_commands.append(np.array(q))
        self.branch = float(q[0])
        self._pose = top_down_pose(q[1:4], float(q[4]))


def test_an_approach_ends_on_the_branch_that_reaches_the_grasp_not_the_one_the_arm_is_on() -> None:
    """The branch changes over the grasp at the tool's height, then a straight line comes down: a joint move that
    also descended swung the open fingers low (stress prioritized_sorting 730: a finger on a box's top edge)."""
    robot = _FoldedBranch(np.array([0.05, 0.0, 0.45]))
    grasp = np.array([0.2, 0.0, 0.02])
    _run_to_the_end(GraspPrimitive(robot, grasp, 0.0, 0.05))  # type: ignore[arg-type]
    assert [q[0] for q in robot.joint_commands] == [robot.OTHER], "one joint move, onto the other branch"
    np.testing.assert_allclose(robot.joint_commands[0][1:4], [grasp[0], grasp[1], 0.45], atol=1e-9)
    lines = [position for position, linear in robot.commands if linear][1:]  # after the rise (none: already high)
    np.testing.assert_allclose(lines[0], grasp + [0.0, 0.0, 0.12], atol=1e-9, err_msg="then straight down above it")
    descend = [position for position in lines if position[2] < 0.05]
    assert len(descend) == 1, "then straight down to the grasp"


def test_a_descent_with_no_straight_line_takes_a_short_joint_move_but_never_a_sweep() -> None:
    grasp = np.array([0.2, 0.0, 0.02])
    short = _NoStraightDescent(np.array([0.05, 0.0, 0.45]), joint_step=0.2)
    _run_to_the_end(GraspPrimitive(short, grasp, 0.0, 0.05))  # type: ignore[arg-type]
    assert len(short.joint_commands) == 1, "the descent went in joint space"
    sweep = _NoStraightDescent(np.array([0.05, 0.0, 0.45]), joint_step=1.5)
    outcome = _outcome(GraspPrimitive(sweep, grasp, 0.0, 0.05))  # type: ignore[arg-type]
    assert not outcome.holding
    assert outcome.reason == "no IK solution for the descend pose" and not sweep.joint_commands
    assert not outcome.reached


class _PushedAside(_RecordingRobot):
    """A descent whose finger lands on something that holds: the arm yields sideways and is still moving."""

    def __init__(self, start: np.ndarray, push: float) -> None:
        super().__init__(start)
        self.push = push
        self.moving = False
        self.stops = 0

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        if linear and pose[2, 3] < 0.05:  # the descent: the tool gets 8 cm down, then is pushed aside
            self.commands.append((pose[:3, 3].copy(), linear))
            self._pose = top_down_pose(pose[:3, 3] + np.array([0.0, self.push, 0.04]), 0.0)
            self.moving = True
            return True
        return super().command_tool_pose(pose, linear)

    def motion_done(self) -> bool:
        return not self.moving

    def stop(self) -> None:
        self.stops += 1
        self.moving = False


def test_a_descent_pushed_aside_stops_there_and_fails_without_closing() -> None:
    """Stress single_target 769: a finger on an item beside a divider pushed the tool 2 cm sideways during the
    descent and the palm struck the divider; the descent now stops once the tool leaves its line."""
    grasp = np.array([0.2, 0.0, 0.02])
    pushed = _PushedAside(np.array([0.2, 0.0, 0.3]), push=0.015)
    outcome = _outcome(GraspPrimitive(pushed, grasp, 0.0, 0.05))  # type: ignore[arg-type]
    assert outcome.failure == "descent_deflected" and "pushed 15 mm aside" in outcome.reason
    assert pushed.stops == 1 and pushed.gripper_commands == [GRIPPER_OPEN], "stopped there, the jaws never closed"
    slight = _PushedAside(np.array([0.2, 0.0, 0.3]), push=0.008)  # a finger pushing clutter aside: the grasp goes on
    primitive = GraspPrimitive(slight, grasp, 0.0, 0.05)  # type: ignore[arg-type]
    _descent_after(primitive, 5)
    assert primitive.phase == "descend" and primitive.outcome is None and slight.stops == 0


def _descent_after(primitive: GraspPrimitive, ticks: int) -> None:
    """Tick the primitive into its descent, then ``ticks`` more."""
    while primitive.phase != "descend":
        primitive.tick()
    for _ in range(ticks):
        primitive.tick()


def test_a_descent_pushed_aside_goes_on_where_the_pushed_grasp_still_clears_the_map() -> None:
    """Clutter under a finger slides aside and the grasp then lifts the target; a wall beside the grasp does not
    give way: pushed toward a 22 cm wall 6 cm off, the palm would meet it and the descent stops."""
    grasp = np.array([0.2, 0.0, 0.02])
    open_table = _PushedAside(np.array([0.2, 0.0, 0.3]), push=0.015)
    primitive = GraspPrimitive(open_table, grasp, 0.0, 0.05, pushed_clear=pushed_grasp_clear(_scene_maps()))  # type: ignore[arg-type]
    _descent_after(primitive, 5)
    assert primitive.phase == "descend" and primitive.outcome is None and open_table.stops == 0
    maps = _scene_maps()
    cols = np.indices(maps.shape)[1]
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    maps.height[(y > 0.06) & (y < 0.08)] = 0.22
    assert pushed_grasp_clear(maps)(grasp, 0.0), "aimed where it was, the grasp clears the wall"
    toward_wall = _PushedAside(np.array([0.2, 0.0, 0.3]), push=0.015)
    outcome = _outcome(GraspPrimitive(toward_wall, grasp, 0.0, 0.05, pushed_clear=pushed_grasp_clear(maps)))  # type: ignore[arg-type]
    assert outcome.failure == "descent_deflected"
    assert toward_wall.stops == 1 and toward_wall.gripper_commands == [GRIPPER_OPEN]
    far = _PushedAside(np.array([0.2, 0.0, 0.3]), push=DESCENT_DEFLECTION_LIMIT + 0.005)
    outcome = _outcome(GraspPrimitive(far, grasp, 0.0, 0.05, pushed_clear=pushed_grasp_clear(_scene_maps())))  # type: ignore[arg-type]
    assert outcome.failure == "descent_deflected", "pushed too far"


def _maps_with_wall() -> HeightMaps:
    """The scene of ``_scene_maps`` plus a 22 cm wall 6 cm from the box centre in +y (outside the RF crop)."""
    maps = _scene_maps()
    cols = np.indices(maps.shape)[1]
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    maps.height[(y > 0.06) & (y < 0.10)] = 0.22
    return maps


def test_the_palm_check_rejects_a_grasp_whose_palm_would_hit_the_wall() -> None:
    maps = _maps_with_wall()
    grasp = np.array([0.2, 0.0, 0.02])
    assert palm_clears(maps, grasp, 0.0), "closing along x: the palm spans x, clear of the wall"
    assert not palm_clears(maps, grasp, math.pi / 2), "closing along y: the palm's end reaches the wall"
    assert palm_clears(_scene_maps(), grasp, math.pi / 2), "without the wall both are clear"


def test_the_finger_check_rejects_a_grasp_whose_finger_would_land_on_a_low_wall() -> None:
    """A 6 cm wall 1.75 cm beside the box: under the palm, but where the open finger comes down."""
    maps = _scene_maps()
    cols = np.indices(maps.shape)[1]
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    maps.height[(y > 0.035) & (y < 0.055)] = 0.06
    grasp = np.array([0.2, 0.0, 0.02])
    assert palm_clears(maps, grasp, math.pi / 2), "the palm passes over the low wall"
    assert not fingers_clear(maps, grasp, math.pi / 2), "closing across the wall: a finger lands on it"
    assert fingers_clear(maps, grasp, 0.0), "closing along the wall: both fingers come down on the table"
    assert fingers_clear(_scene_maps(), grasp, math.pi / 2), "without the wall both are clear"


def test_the_edge_of_a_tall_box_top_is_no_grasp_though_both_fingers_clear() -> None:
    """Stress soft_cover seed 57: beside a 22 cm box the network chose the box top's edge; one finger came
    down beside the box, the other on its top, no higher than what it was to close on."""
    maps = _scene_maps()
    rows, cols = np.indices(maps.shape)
    x = maps.origin[0] + (rows + 0.5) * maps.resolution
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    maps.height[(y > 0.06) & (y < 0.18) & (np.abs(x - 0.2) < 0.11)] = 0.217
    edge = np.array([0.2, 0.062, 0.197])
    assert fingers_clear(maps, edge, math.pi / 2), "the near finger lands on the top it closes on"
    assert not jaws_span(maps, edge, math.pi / 2), "closing across the box: its top reaches on past the jaws"
    assert not jaws_span(maps, edge, 0.0), "closing along it: 22 cm"


def test_the_corner_of_a_tall_box_is_no_grasp_though_both_fingers_clear() -> None:
    """Stress soft_cover seed 75: at the corner of a box turned to the closing axis both fingers come down
    on the table; what lies between them is a box top reaching on for 25 cm, not an item."""
    maps = _scene_maps()
    rows, cols = np.indices(maps.shape)
    x = maps.origin[0] + (rows + 0.5) * maps.resolution
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    center, turn = np.array([0.15, -0.05]), math.pi / 4
    along = (x - center[0]) * math.cos(turn) + (y - center[1]) * math.sin(turn)
    across = -(x - center[0]) * math.sin(turn) + (y - center[1]) * math.cos(turn)
    maps.height[(np.abs(along) <= 0.06) & (np.abs(across) <= 0.115)] = 0.217
    rotation = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    corner = center + rotation @ np.array([0.06, 0.115])
    bisector = rotation @ np.array([1.0, 1.0]) / math.sqrt(2.0)  # out of the corner, 45 degrees to both sides
    grasp = np.array([*(corner - 0.01 * bisector), 0.197])
    yaw = math.atan2(bisector[1], bisector[0]) + math.pi / 2  # closing across the corner's 2 cm tip
    assert fingers_clear(maps, grasp, yaw) and palm_clears(maps, grasp, yaw)
    assert not jaws_span(maps, grasp, yaw)
    assert jaws_span(_scene_maps(), np.array([0.2, 0.0, 0.02]), math.pi / 2), "a 5 cm item fits between the jaws"


def test_a_tall_box_top_is_judged_on_the_seen_map_where_the_cautious_map_breaks_it_up() -> None:
    """Stress single_target seed 471: the cautious map raised cells of an 18.5 cm box's top to the next voxel
    boundary, 1 cm up, and the jaws spanned such a patch; they closed on the box's top (a contact, nothing held).
    The seen map holds the top whole: what the jaws close on is judged on both."""
    from fakes import BoxWorld

    seen = _scene_maps()
    rows, cols = np.indices(seen.shape)
    x = seen.origin[0] + (rows + 0.5) * seen.resolution
    y = seen.origin[1] + (cols + 0.5) * seen.resolution
    seen.height[:] = 0.0
    seen.height[(np.abs(x - 0.2) <= 0.0575) & (np.abs(y) <= 0.1035)] = 0.185
    grasp = np.array([0.2, 0.05, 0.165])
    cautious = replace(seen, height=seen.height.copy())
    cautious.height[np.hypot(x - grasp[0], y - grasp[1]) <= 0.015] = 0.195
    decision = GraspDecision(0, 0, 0, 1.0, np.zeros((1, 1)), grasp, 0.0)
    robot = BoxWorld([]).robot
    assert jaws_span(cautious, grasp, 0.0), "alone, the cautious map's 3 cm patch fits between the jaws"
    assert not jaws_span(seen, grasp, 0.0), "the seen top reaches 11.5 cm along the jaws"
    assert not feasibility(cautious, robot, seen=seen)(decision)
    item = np.array([0.2, 0.0, 0.02])
    assert feasibility(_scene_maps(), robot, seen=_scene_maps())(replace(decision, position=item, yaw=math.pi / 2))


def test_the_top_edge_of_a_divider_is_no_item_though_the_jaws_span_it() -> None:
    """Stress single_target seed 197: the network rated a divider's 2 cm top ridge, 5 cm from the target, best;
    the jaws closed on it eight times, each a contact, none a grasp."""
    maps = _scene_maps()
    rows, cols = np.indices(maps.shape)
    x = maps.origin[0] + (rows + 0.5) * maps.resolution
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    maps.height[(np.abs(x - 0.2) < 0.04) & (np.abs(y - 0.06) < 0.01)] = 0.236  # 8 cm of its top seen
    ridge = np.array([0.2, 0.06, 0.216])
    across, aslant = math.pi / 2, math.pi / 2 - 0.65  # 0.65 rad: seed 197's grasps closed up to 37 deg aslant
    assert fingers_clear(maps, ridge, across) and jaws_span(maps, ridge, across)
    assert fingers_clear(maps, ridge, aslant) and jaws_span(maps, ridge, aslant), "one finger on the ridge itself"
    assert not closes_on_item(maps, ridge), "a wall 24 cm high, 19 cm above the table either side of it"
    assert closes_on_item(maps, np.array([0.2, 0.0, 0.02])), "the 5 cm item beside it"


def test_the_top_of_a_tall_heap_is_an_item() -> None:
    """Stress multi_pile seed 230: five items heaped in an open box, the top one 15-16 cm up; a rule on height
    alone refused every grasp there (ten refusals, the trial lost)."""
    maps = _scene_maps()
    rows, cols = np.indices(maps.shape)
    x = maps.origin[0] + (rows + 0.5) * maps.resolution
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    maps.height[(np.abs(x - 0.2) < 0.06) & (np.abs(y) < 0.06)] = 0.09  # the items under it
    maps.height[(np.abs(x - 0.2) < 0.02) & (np.abs(y) < 0.015)] = 0.16
    top = np.array([0.2, 0.0, 0.14])
    assert closes_on_item(maps, top)
    alone = _scene_maps()
    alone.height[(np.abs(x - 0.2) < 0.02) & (np.abs(y) < 0.015)] = 0.16
    assert not closes_on_item(alone, top), "16 cm up with nothing under either finger: a wall's end"


class _FixedInTheJaws(_RecordingRobot):
    """The jaws close on something fixed (a divider): the lift is commanded but the tool does not rise."""

    def __init__(self, start: np.ndarray) -> None:
        super().__init__(start)
        self.closed = False

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        if self.closed:  # the lift: accepted, but the arm stays where it is
            self.commands.append((pose[:3, 3].copy(), linear))
            return True
        return super().command_tool_pose(pose, linear)

    def command_gripper(self, opening: float) -> None:
        super().command_gripper(opening)
        self.closed = opening == 0.0

    def motion_done(self) -> bool:
        return not self.closed


def _failed_grasp(robot: object) -> tuple[str, int]:
    """Run a grasp at (0.2, 0, 0.19) that must end holding nothing: its reason and the ticks it took."""
    primitive = GraspPrimitive(robot, np.array([0.2, 0.0, 0.19]), 0.0, 0.05)  # type: ignore[arg-type]
    ticks = 0
    while primitive.tick():
        ticks += 1
    assert primitive.outcome is not None and not primitive.outcome.holding
    return primitive.outcome.reason, ticks


def test_a_lift_that_does_not_rise_holds_nothing_and_lets_go() -> None:
    robot = _FixedInTheJaws(np.array([0.2, 0.0, 0.3]))
    assert _failed_grasp(robot)[0] == "the lift stalled: the jaws hold something fixed"
    assert robot.gripper_commands[-1] == GRIPPER_OPEN, "the jaws open again"


class _BlockedDescent(_RecordingRobot):
    """A box top 8 cm above the grasp point stops the descent: the tool stays there, never settling."""

    blocked = False

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        pose = np.array(pose)
        self.blocked = float(pose[2, 3]) < 0.27
        pose[2, 3] = max(float(pose[2, 3]), 0.27)
        return super().command_tool_pose(pose, linear)

    def motion_done(self) -> bool:
        return not self.blocked


def test_a_descent_stopped_above_the_grasp_does_not_close_there() -> None:
    robot = _BlockedDescent(np.array([0.2, 0.0, 0.35]))
    reason, ticks = _failed_grasp(robot)
    assert reason == "the descent stopped 8 cm above the grasp: something is in the way"
    assert 0.0 not in robot.gripper_commands, "the jaws never closed"
    assert ticks < PHASE_TIMEOUTS["descend"] / 0.05 / 2, "it stopped pressing once the tool stopped going down"


class _ForcedApart(_RecordingRobot):
    """Fingers that straddle a divider: after the close the jaws read wider than fully open."""

    def gripper_opening(self) -> float:
        return 0.109


def test_jaws_forced_wider_than_open_hold_nothing() -> None:
    reason, _ = _failed_grasp(_ForcedApart(np.array([0.2, 0.0, 0.3])))
    assert reason == "the jaws are forced 109 mm apart: they closed on a wall, not an item"


def test_decide_takes_the_best_grasp_that_passes_the_check() -> None:
    policy = GraspPolicy("heuristic")
    attention = rf_attention(_scene_maps(), _tag())
    best = policy.decide(attention)
    rejected: list[tuple[int, int, int]] = []

    def not_the_best(decision: object) -> bool:
        key = (decision.rotation, decision.row, decision.col)  # type: ignore[attr-defined]
        if key == (best.rotation, best.row, best.col):
            rejected.append(key)
            return False
        return True

    chosen = policy.decide(attention, feasible=not_the_best)
    assert rejected and (chosen.rotation, chosen.row, chosen.col) != rejected[0]
    assert chosen.q_value <= best.q_value
    never = policy.decide(attention, feasible=lambda decision: False, max_candidates=5)
    assert (never.rotation, never.row, never.col) == (best.rotation, best.row, best.col), "none passes: the best"
    assert not never.feasible and chosen.feasible and best.feasible


class _BlockedApproach(_RecordingRobot):
    """A wall the map put too low stands across the way in: level moves stop at x = 0.12."""

    def command_tool_pose(self, pose: np.ndarray, linear: bool = False) -> bool:
        pose = np.array(pose)
        if self.commands and pose[0, 3] > 0.12 and self._pose[0, 3] <= 0.12:
            pose[0, 3] = 0.12
        return super().command_tool_pose(pose, linear)


def test_an_approach_stopped_short_of_the_grasp_does_not_descend_from_there() -> None:
    robot = _BlockedApproach(np.array([0.05, 0.0, 0.30]))
    reason, _ = _failed_grasp(robot)
    assert reason == "the approach stopped 8 cm short of the grasp: something is in the way"
    assert min(position[2] for position, _ in robot.commands) >= 0.30, "no descent"
    assert 0.0 not in robot.gripper_commands, "the jaws never closed"


def _maps_with_open_box() -> HeightMaps:
    """A 2 cm high item on the 1 cm floor of an open box (walls 8 cm out) at (0.2, 0.0)."""
    maps = _scene_maps()
    rows, cols = np.indices(maps.shape)
    x = maps.origin[0] + (rows + 0.5) * maps.resolution
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    inside = (np.abs(x - 0.2) < 0.08) & (np.abs(y) < 0.08)
    maps.height[:] = 0.0
    maps.height[inside] = 0.01
    maps.height[inside & ((np.abs(x - 0.2) > 0.07) | (np.abs(y) > 0.07))] = 0.08
    maps.height[(np.abs(x - 0.2) < 0.015) & (np.abs(y) < 0.015)] = 0.03
    return maps


def test_an_item_on_the_floor_of_an_open_box_is_grasped_over_that_floor() -> None:
    from rfgrasp_bt.grasping.observation import pixel_to_grasp

    maps = _maps_with_open_box()
    row, col = maps.world_to_pixel(np.array([0.2, 0.0]))
    assert pixel_to_grasp(maps, row, col)[2] == pytest.approx(0.015), "without the jaws' yaw: over the table"
    assert pixel_to_grasp(maps, row, col, yaw=0.0)[2] == pytest.approx(0.031), "the fingertips stay off the floor"
    tips = pixel_to_grasp(maps, row, col, yaw=0.0)[2] - (GRIPPER.tip_z - UR5E.flange_to_tool[2, 3])
    assert tips > 0.01 + 0.005, "the tips 5 mm over the floor read 1 cm up, which the map may put a few mm too low"
    on_table = _scene_maps()
    row, col = on_table.world_to_pixel(np.array([0.2, 0.0]))
    assert pixel_to_grasp(on_table, row, col, yaw=0.0)[2] == pytest.approx(0.02), "on the table: 2 cm into the item"


def _heap_beside_a_rim(rim: bool) -> HeightMaps:
    """An open box (1 cm floor, 10 cm walls 1 cm thick, 8 cm out from (0.2, 0.0)) with a heap item 11 cm up
    against its +x wall; ``rim=False``: no box, the wall's place taken by a 4 cm item 10 cm high."""
    maps = _scene_maps()
    rows, cols = np.indices(maps.shape)
    x = maps.origin[0] + (rows + 0.5) * maps.resolution
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    maps.height[:] = 0.0
    if rim:
        outer = (np.abs(x - 0.2) < 0.08) & (np.abs(y) < 0.08)
        maps.height[outer] = 0.10
        maps.height[(np.abs(x - 0.2) < 0.07) & (np.abs(y) < 0.07)] = 0.01
    else:
        maps.height[(np.abs(x - 0.275) < 0.02) & (np.abs(y) < 0.02)] = 0.10
    maps.height[(np.abs(x - 0.23) < 0.025) & (np.abs(y) < 0.025)] = 0.11
    return maps


def test_a_finger_does_not_come_down_through_an_open_box_s_rim() -> None:
    from rfgrasp_bt.grasping.clearance import fingers_off_fixtures

    grasp = np.array([0.2275, 0.0, 0.09])  # the +x finger over the wall (x 0.27-0.28), the tips at 8 cm
    boxed, loose = _heap_beside_a_rim(rim=True), _heap_beside_a_rim(rim=False)
    assert fingers_clear(boxed, grasp, 0.0) and fingers_clear(loose, grasp, 0.0), "both pass the height test"
    assert not fingers_off_fixtures(boxed, grasp, 0.0), "the rim is a fixture: the finger would land on it"
    assert fingers_off_fixtures(loose, grasp, 0.0), "an item there slides aside"
    assert fingers_off_fixtures(boxed, np.array([0.2275, 0.0, 0.116]), 0.0), "the tips 6 mm above the rim: clear"
    # Stress multi_pile 743: the tips 1 mm under a rim the map read level with them; the finger landed on it.
    assert not fingers_off_fixtures(boxed, np.array([0.2275, 0.0, 0.109]), 0.0), "the tips level with the rim"
    assert not fingers_off_fixtures(boxed, np.array([0.2275, 0.0, 0.113]), 0.0), "3 mm over it: too close"
    across = np.array([0.23, 0.0, 0.09])  # closing along y: both fingers over the heap item and the floor
    assert fingers_off_fixtures(boxed, across, math.pi / 2)


def test_the_camera_check_covers_the_housing_s_ends() -> None:
    """Stress single_target seed 483: the end of the 9.9 cm camera housing, 4.2 cm from its centre, struck a box
    that a 3 cm circle round the camera missed."""
    from rfgrasp_bt.grasping.clearance import CAMERA_RADIUS, camera_clears
    from rfgrasp_bt.motion.grasp import camera_body_ends, wrist_points

    grasp = np.array([0.2, 0.0, 0.02])
    camera = wrist_points(grasp, 0.0, UR5E)[-1]
    ends = camera_body_ends(grasp, 0.0, UR5E)
    along = (ends[0] - camera)[:2] / np.linalg.norm((ends[0] - camera)[:2])
    maps = _scene_maps()
    rows, cols = np.indices(maps.shape)
    xy = np.stack(
        [maps.origin[0] + (rows + 0.5) * maps.resolution, maps.origin[1] + (cols + 0.5) * maps.resolution], -1
    )
    beyond = (xy - camera[:2]) @ along
    maps.height[
        (beyond > CAMERA_RADIUS + 0.012)
        & (beyond < 0.08)
        & (np.abs((xy - camera[:2]) @ np.array([-along[1], along[0]])) < 0.01)
    ] = 0.22
    assert not camera_clears(maps, grasp, 0.0), "the housing's end would come down on the box"
    assert camera_clears(maps, grasp, math.pi), "the half turn puts it on the other side"
    assert camera_clears(_scene_maps(), grasp, 0.0)


def test_the_camera_check_rejects_the_half_turn_whose_camera_comes_down_on_a_tall_box() -> None:
    from rfgrasp_bt.grasping.clearance import camera_clears
    from rfgrasp_bt.motion.grasp import wrist_points

    grasp = np.array([0.2, 0.0, 0.02])
    camera_xy = wrist_points(grasp, 0.0, UR5E)[-1][:2]
    maps = _scene_maps()
    rows, cols = np.indices(maps.shape)
    x = maps.origin[0] + (rows + 0.5) * maps.resolution
    y = maps.origin[1] + (cols + 0.5) * maps.resolution
    maps.height[np.hypot(x - camera_xy[0], y - camera_xy[1]) < 0.03] = 0.22  # a tall box under the camera
    assert not camera_clears(maps, grasp, 0.0), "the camera would land on the box"
    assert camera_clears(maps, grasp, math.pi), "the half turn puts it on the other side"
    assert camera_clears(_scene_maps(), grasp, 0.0)


class _ReachesUpTo(_RecordingRobot):
    """An arm near its base axis: top-down poses above ``ceiling`` have no IK solution."""

    def __init__(self, start: np.ndarray, ceiling: float) -> None:
        super().__init__(start)
        self.ceiling = ceiling

    def solve_ik(self, pose: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray | None:
        return None if pose[2, 3] > self.ceiling else super().solve_ik(pose, seed)


def test_a_lift_near_the_base_axis_stops_as_high_as_the_arm_reaches() -> None:
    from rfgrasp_bt.motion.carry import CARRY_HEIGHT, lift_steps

    (reachable,) = lift_steps(_ReachesUpTo(np.array([-0.1, -0.07, 0.2]), ceiling=0.3))  # type: ignore[arg-type]
    assert 0.25 < reachable.position[2] <= 0.3, "as high as the arm reaches, below the carry height"
    assert lift_steps(_ReachesUpTo(np.array([-0.1, -0.07, 0.2]), ceiling=0.1)) == [], "nothing higher: no lift"  # type: ignore[arg-type]
    (full,) = lift_steps(_ReachesUpTo(np.array([0.3, 0.0, 0.2]), ceiling=1.0))  # type: ignore[arg-type]
    assert full.position[2] == pytest.approx(CARRY_HEIGHT)

"""rf_visual_servo / exploration_done on the pybullet world: eq. (2) is met, safely, and RF saves travel."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from planning_scenes import servo_scenario

from rfgrasp_bt.interfaces import CameraFrame, TagEstimate
from rfgrasp_bt.kinematics import UR5E
from rfgrasp_bt.perception import WorkspaceMap
from rfgrasp_bt.planning import CameraModel
from rfgrasp_bt.registry import default_registry
from rfgrasp_bt.sim import SimWorld, load_world
from rfgrasp_bt.skill import SkillContext, Status
from rfgrasp_bt.skills.servoing import ExplorationDone, RFVisualServo, run_planner, shared_map

EPC = "E200-0000-0001"
MAX_TICKS = 2500


@dataclass
class ServoRun:
    status: Status
    message: str
    world: SimWorld
    context: SkillContext
    estimate: TagEstimate | None  # the servo's final (fused) RF estimate
    joints: np.ndarray  # (ticks, 6) measured every tick
    views: list[np.ndarray]  # T_world_camera of every frame the servo captured


def run_servo(scenario: dict, seed: int, rf_bias: bool, **bindings: object) -> ServoRun:
    world = load_world(scenario, seed=seed)
    estimate = world.rfid.locate(EPC) if rf_bias else None
    skill = RFVisualServo("servo", {"target": estimate, "rf_bias": rf_bias, **bindings})
    context = SkillContext(world)
    skill.setup(context=context)
    views: list[np.ndarray] = []
    capture = world.camera.capture

    def recording_capture() -> CameraFrame:  # a test-side spy on the frames the skill takes
        frame = capture()
        views.append(frame.T_world_camera)
        return frame

    world.camera.capture = recording_capture
    joints = []
    for _ in range(MAX_TICKS):
        skill.tick_once()
        if skill.status != Status.RUNNING:
            break
        world.step()
        joints.append(world.robot.joint_positions())
    world.camera.capture = capture
    joints = np.array(joints).reshape(-1, 6)
    return ServoRun(skill.status, skill.feedback_message, world, context, skill.estimate, joints, views)


def in_view(world: SimWorld, point: np.ndarray, T_world_camera: np.ndarray | None = None) -> bool:
    """Whether a world point lies inside the wrist camera's frustum (now, or at a given camera pose)."""
    frame = world.camera.capture()
    camera = CameraModel.from_intrinsics(frame.intrinsics, frame.width, frame.height, frame.depth_range)
    pose = frame.T_world_camera if T_world_camera is None else T_world_camera
    p = np.linalg.inv(pose) @ np.append(point, 1.0)
    return bool(
        camera.near < p[2] < camera.far
        and abs(p[0]) < p[2] * np.tan(camera.half_fov_x)
        and abs(p[1]) < p[2] * np.tan(camera.half_fov_y)
    )


def start_view_hides_the_target(scenario: dict, seed: int) -> bool:
    with load_world(scenario, seed=seed) as world:
        start = WorkspaceMap()
        start.integrate(world.camera.capture())
        tag = world.ground_truth.tag_position(EPC)
        return not start.termination(tag).done and world.ground_truth.visible_pixels("target") == 0


def assert_safe(run: ServoRun) -> None:
    """No joint limit violation on any tick, no collision recorded by the sim."""
    assert np.all(run.joints >= UR5E.lower_limits) and np.all(run.joints <= UR5E.upper_limits)
    assert run.world.metrics()["collisions"] == 0, run.world.ground_truth.collision_log


def test_skills_are_registered() -> None:
    registry = default_registry()
    assert registry.get("rf_visual_servo") is RFVisualServo
    assert registry.get("exploration_done") is ExplorationDone


@pytest.mark.parametrize("seed", [0])
def test_servo_looks_behind_the_box_until_eq2_holds(seed: int) -> None:
    scenario = servo_scenario(seed, occlusions=1)
    assert start_view_hides_the_target(scenario, seed)
    run = run_servo(scenario, seed, rf_bias=True)
    with run.world:
        assert run.status == Status.SUCCESS, run.message
        assert "eq. (2) met" in run.message
        assert shared_map(run.context).termination(run.estimate.position).done
        tag = run.world.ground_truth.tag_position(EPC)
        assert in_view(run.world, tag)
        assert run.world.ground_truth.visible_pixels("target") > 0
        metrics = run.context.metrics.as_dict()
        assert metrics["replans"] >= 1 and metrics["planning_time"] > 0 and metrics["exploration_distance"] > 0.05
        assert_safe(run)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_servo_range_of_seeded_scenes(seed: int) -> None:
    scenario = servo_scenario(seed, occlusions=1)
    assert start_view_hides_the_target(scenario, seed)
    run = run_servo(scenario, seed, rf_bias=True)
    with run.world:
        assert run.status == Status.SUCCESS, run.message
        tag = run.world.ground_truth.tag_position(EPC)
        assert not in_view(run.world, tag, run.views[0]) or start_view_hides_the_target(scenario, seed)
        assert any(in_view(run.world, tag, view) for view in run.views[1:])  # it looked behind the wall
        assert_safe(run)


@pytest.mark.slow
def test_rf_biased_explorer_travels_less_than_the_unbiased_one() -> None:
    """Over seeded scenes with 3 occlusions (the ratio is printed; the paper reports up to 50% less)."""
    travelled = {True: [], False: []}
    for seed in range(3):
        scenario = servo_scenario(seed, occlusions=3)
        assert start_view_hides_the_target(scenario, seed)
        for rf_bias in (True, False):
            run = run_servo(scenario, seed, rf_bias=rf_bias)
            with run.world:
                assert run.status in (Status.SUCCESS, Status.FAILURE), run.message
                assert_safe(run)
                travelled[rf_bias].append(run.world.metrics()["travelled_distance"])
    ratio = sum(travelled[True]) / sum(travelled[False])
    print(f"RF-biased / unbiased travelled distance: {ratio:.2f} ({travelled[True]} vs {travelled[False]})")
    assert ratio < 1.0


def test_the_searches_of_a_run_share_its_planners_solvers_and_a_new_run_starts_afresh() -> None:
    """Building a solver takes about a second per problem shape: a run builds each once, whatever the number of
    searches, and a second search is not warm-started from the first one's plan. Another run has its own planner."""
    run = run_servo(servo_scenario(0), 0, rf_bias=True)
    with run.world:
        assert run.status == Status.SUCCESS, run.message
        (planner,) = [v for k, v in run.context.resources.items() if k.startswith("gbsp_planner/")]
        solvers = dict(planner._solvers)
        assert solvers, "the search planned"
        # Search again from the start, with nothing mapped: the same run, so the same planner.
        run.world.robot.command_joints(run.joints[0])
        for _ in range(400):
            run.world.step()
            if run.world.robot.motion_done():
                break
        run.context.resources["workspace_map"] = WorkspaceMap()
        second = RFVisualServo("again", {"target": run.estimate, "rf_bias": True, "horizon": planner.config.horizon})
        second.setup(context=run.context)
        for _ in range(MAX_TICKS):
            second.tick_once()
            if second._replans or second.status != Status.RUNNING:
                break
            run.world.step()
        assert second._replans == 1 and second._planner is planner
        assert all(planner._solvers[key] is solver for key, solver in solvers.items()), "no solver was rebuilt"
        frame = run.world.camera.capture()
        camera = CameraModel.from_intrinsics(frame.intrinsics, frame.width, frame.height, frame.depth_range)
        assert run_planner(SkillContext(run.world), camera, planner.config.horizon) is not planner


def test_exploration_budget_failure_says_so() -> None:
    run = run_servo(servo_scenario(0, occlusions=1), 0, rf_bias=True, budget=0.05)
    with run.world:
        assert run.status == Status.FAILURE
        assert "budget" in run.message
        assert run.context.metrics.as_dict()["exploration_distance"] > 0.05


def test_replan_limit_failure_says_so() -> None:
    run = run_servo(servo_scenario(0, occlusions=1), 0, rf_bias=True, max_replans=1, execute_steps=1)
    with run.world:
        assert run.status == Status.FAILURE
        assert "criterion not met after 1 replans" in run.message


def test_rf_servo_without_a_tag_estimate_fails_with_a_reason() -> None:
    with load_world(servo_scenario(0, occlusions=1)) as world:
        skill = RFVisualServo("servo", {"rf_bias": True})
        skill.setup(context=SkillContext(world))
        skill.tick_once()
        assert skill.status == Status.FAILURE
        assert "needs a target tag estimate" in skill.feedback_message


def test_a_tag_off_the_table_fails_the_search_at_once_instead_of_spending_the_budget() -> None:
    """An item that slipped out of the jaws over the table's edge: no view of it is reachable."""
    with load_world(servo_scenario(0, occlusions=1)) as world:
        fallen = TagEstimate(EPC, np.array([0.75, -0.2, 0.15]), np.eye(3) * 0.02**2)
        skill = RFVisualServo("servo", {"target": fallen, "rf_bias": True})
        context = SkillContext(world)
        skill.setup(context=context)
        skill.tick_once()
        assert skill.status == Status.FAILURE
        assert skill.feedback_message.startswith("the tag's estimate (0.75, -0.20) lies off the table")
        assert context.metrics.as_dict().get("replans", 0) == 0
        on_the_edge = TagEstimate(EPC, np.array([0.43, -0.2, 0.03]), np.eye(3) * 0.02**2)  # within the slack
        skill = RFVisualServo("servo", {"target": on_the_edge, "rf_bias": True})
        skill.setup(context=SkillContext(world))
        skill.tick_once()
        assert skill.status == Status.RUNNING


def test_exploration_done_condition_fails_at_the_hidden_start_then_holds_after_the_servo() -> None:
    scenario = servo_scenario(0, occlusions=1)
    with load_world(scenario) as world:
        estimate = world.rfid.locate(EPC)
        condition = ExplorationDone("done?", {"target": estimate})
        condition.setup(context=SkillContext(world))
        condition.tick_once()
        assert condition.status == Status.FAILURE
        assert "trace" in condition.feedback_message
    run = run_servo(scenario, 0, rf_bias=True)
    with run.world:
        condition = ExplorationDone("done?", {"target": run.estimate})
        condition.setup(context=run.context)
        condition.tick_once()
        assert condition.status == Status.SUCCESS


@pytest.mark.slow
def test_a_stalled_search_moves_to_a_clear_view_over_the_box() -> None:
    """Sorting scene, seed 3: the optimiser pins the camera against the front of the 22 cm box that hides
    the first fragile item; the stall recovery takes it over the box to a view that meets eq. (2)."""
    world = load_world("prioritized_sorting", seed=3)
    estimate = world.rfid.locate("E200-0000-0101")
    skill = RFVisualServo("servo", {"target": estimate})
    context = SkillContext(world)
    skill.setup(context=context)
    for _ in range(MAX_TICKS):
        skill.tick_once()
        if skill.status != Status.RUNNING:
            break
        world.step()
    assert skill.status == Status.SUCCESS, skill.feedback_message
    assert context.metrics.values.get("servo_reseeds", 0) >= 1
    assert context.metrics.values["exploration_distance"] < 5.0
    camera = world.robot.camera_pose()[:3, 3]
    assert camera[0] > 0.18 or camera[2] > 0.45, "the camera ended past or high over the box, not in front of it"
    world.close()


def test_a_blocked_motion_is_stopped_at_once_and_backed_out_of() -> None:
    """The arm stops short on something the plan missed (a test-side spy swallows one waypoint, so the arm
    stays put with its motion pending): the servo stops it within about half a second, sends it back to
    where that motion started, and replans, instead of pressing on for the waypoint's whole time budget."""
    world = load_world(servo_scenario(0), seed=0)
    robot = world.robot
    estimate = world.rfid.locate(EPC)
    skill = RFVisualServo("servo", {"target": estimate})
    context = SkillContext(world)
    skill.setup(context=context)
    forward_joints, forward_done, forward_stop = robot.command_joints, robot.motion_done, robot.stop
    log: list[tuple[str, np.ndarray]] = []
    state = {"commands": 0, "blocked": False}

    def command_joints(q: np.ndarray) -> None:
        state["commands"] += 1
        log.append(("command", robot.joint_positions().copy()))
        if state["commands"] == 2:  # the plan's second waypoint runs into something
            state["blocked"] = True
            return
        forward_joints(q)
        log[-1] = ("command", np.array(q))

    def stop() -> None:
        state["blocked"] = False
        log.append(("stop", robot.joint_positions().copy()))
        forward_stop()

    robot.command_joints, robot.stop = command_joints, stop
    robot.motion_done = lambda: False if state["blocked"] else forward_done()
    ticks_blocked = 0
    for _ in range(400):
        skill.tick_once()
        if skill.status != Status.RUNNING or len(log) >= 4:
            break
        world.step()
        ticks_blocked += state["blocked"]
    world.close()
    kinds = [kind for kind, _ in log]
    assert kinds[:4] == ["command", "command", "stop", "command"], kinds
    assert ticks_blocked * world.control_period <= 0.6, "stopped about half a second after it stopped moving"
    blocked_start, retreat_goal = log[1][1], log[3][1]
    np.testing.assert_allclose(retreat_goal, blocked_start, atol=1e-9, err_msg="back to where the motion started")
    assert context.metrics.values["servo_blocked_moves"] == 1


def test_a_plan_is_executed_only_up_to_where_it_would_take_the_gripper_into_space_no_frame_has_seen() -> None:
    """Paper M4N13/25: the planner plans around the boxes the map holds; a box no frame had seen stood where
    the plan took the palm. The servo runs a plan's waypoints up to the first that goes deeper into unseen
    space, so the next frame shows what stands there first."""
    from rfgrasp_bt.motion import top_down_pose
    from rfgrasp_bt.skills.servoing import seen_prefix

    scenario = servo_scenario(0)
    world = load_world(scenario, seed=0)
    world_map = WorkspaceMap()
    world_map.integrate(world.camera.capture())
    robot = world.robot
    q = robot.joint_positions()
    wall = np.array(scenario["occluders"][0]["position"][:2])
    behind = np.array(scenario["objects"][0]["position"][:2])
    in_front = wall - 1.5 * (behind - wall)
    over_the_seen_table = robot.solve_ik(top_down_pose(np.array([*in_front, 0.25]), 0.0))
    low_behind_the_wall = robot.solve_ik(top_down_pose(np.array([*behind, 0.12]), 0.0))
    assert over_the_seen_table is not None and low_behind_the_wall is not None
    route = [over_the_seen_table, low_behind_the_wall, over_the_seen_table]
    assert len(seen_prefix(world_map, q, route, UR5E)) == 1, "up to the wall's shadow"
    assert seen_prefix(world_map, q, route[1:], UR5E) == []
    assert len(seen_prefix(world_map, q, route[:1], UR5E)) == 1
    world.close()


def test_a_reseed_route_stops_where_it_would_go_into_space_no_frame_saw() -> None:
    """Paper M5N15 seed 72: the reseed's last leg down to its view of the tag put a finger on a box no frame had seen
    (the map showed every sphere 21 cm clear). The route ends at its last IK sample before the unseen space."""
    from rfgrasp_bt.motion import top_down_pose
    from rfgrasp_bt.skills.servoing import seen_route

    scenario = servo_scenario(0)
    world = load_world(scenario, seed=0)
    world_map = WorkspaceMap()
    world_map.integrate(world.camera.capture())
    robot = world.robot
    wall = np.array(scenario["occluders"][0]["position"][:2])
    behind = np.array(scenario["objects"][0]["position"][:2])
    in_front = wall - 1.5 * (behind - wall)
    over_the_seen_table = top_down_pose(np.array([*in_front, 0.25]), 0.0)
    low_behind_the_wall = top_down_pose(np.array([*behind, 0.12]), 0.0)
    assert seen_route(world_map, robot, [over_the_seen_table], UR5E) == [over_the_seen_table]
    route = seen_route(world_map, robot, [over_the_seen_table, low_behind_the_wall], UR5E)
    assert len(route) == 2 and route[0] is over_the_seen_table, "the first leg whole, the second cut short"
    stop = route[1][:3, 3]
    share = np.dot(stop[:2] - in_front, behind - in_front) / np.dot(behind - in_front, behind - in_front)
    assert 0.0 < share < 1.0 and stop[2] > 0.12, "stopped on the way, above and before the wall's shadow"
    world.close()

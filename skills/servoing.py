"""RF-visual servoing skills: ``rf_visual_servo`` (explore until eq. (2) holds) and ``exploration_done``.

``rf_visual_servo`` runs the paper's receding-horizon loop one bounded piece per tick:

1. *observe*: capture a wrist frame, fuse it into the shared ``workspace_map``, re-locate the tag
   over RF (all reads fused), and test the termination criterion (eq. (2); the colour baseline: more
   than 100 green pixels in the frame); FAILURE once the tool tip has travelled past the budget;
2. *plan*: occluded-region Gaussians and obstacle boxes from the map, then one GBSP solve
   (warm-started from the previous plan). A solve is this tick's bounded work: on two shared cores
   a cold first solve of a search takes 0.2-0.5 s, a warm re-solve about 0.1 s (see
   ``benchmarks/bench_planning.py``); the first plan of a search also builds fresh solvers (about
   0.5 s per problem shape), and the first use of a shape in a process builds it (seconds). In
   real-time mode (:mod:`rfgrasp_bt.realtime`) the build and the solve run in the runtime's worker
   instead (:meth:`~rfgrasp_bt.skill.SkillContext.compute`), the node RUNNING meanwhile (phase
   ``planning``); halted then, it drops the plan and stops the arm. There the arm does not wait for
   the solve either: it goes on to the previous plan's next waypoint (the *bridge*), and the new plan
   starts from that waypoint, so it replaces the old one where the arm will be when it arrives
   (planned on the frame taken one waypoint earlier). Lock-step runs keep the plain loop: the solve
   costs them no time;
3. *move*: command the plan's first ``execute_steps`` joint waypoints one after the other, polling
   ``motion_done`` (RUNNING meanwhile), then observe again.

Two recoveries sit outside the optimiser, each a plain Cartesian motion. A search that stalls (the
camera stays within ``_STALL_RADIUS`` over ``_STALL_REPLANS`` replans, the criterion unmet: the
optimiser pinned in a local minimum against a box), or a plan that holds still, moves the camera to a
view of the tag the arm can reach, over the tops of the mapped boxes
(:func:`~rfgrasp_bt.planning.ranked_viewpoints`, :func:`~rfgrasp_bt.planning.over_the_top`), at most
``_MAX_RESEEDS`` times per search, and replans from there. A plan that holds still once those are
spent (or without RF) lifts the tool (a back-off), at most ``_MAX_BACK_OFFS`` times. A motion that
stops short, pressing on something (:data:`_BLOCKED_SECONDS` without a joint turning), is stopped at
once and backed out of: the arm returns to where that motion started, then observes and replans; a
second blocked motion in a row counts as a stalled search, and a later reseed avoids the views whose
route was blocked.

With ``rf_bias: false`` the same skill is the paper's unbiased explorer: uniform beta, no tag, no RF
seed, and the green-pixel test to stop.
"""

from __future__ import annotations

import functools
from concurrent.futures import Future
from typing import TYPE_CHECKING

import numpy as np

from rfgrasp_bt.config import WORKSPACE, ServoingConfig
from rfgrasp_bt.interfaces import CameraFrame, Robot, TagEstimate
from rfgrasp_bt.kinematics import ArmModel, arm_spheres, sphere_centres
from rfgrasp_bt.motion import ALL_SPHERES, move_straight_or_joint, way_clear
from rfgrasp_bt.motion.links import way_samples
from rfgrasp_bt.perception.color import count_green_pixels
from rfgrasp_bt.perception.rf_reads import fuse_reads
from rfgrasp_bt.registry import register_skill
from rfgrasp_bt.skill import InputPort, Skill, SkillContext, Status

if TYPE_CHECKING:  # casadi, scipy and rerun are imported when a search runs, not when it is registered
    from rfgrasp_bt.perception import WorkspaceMap
    from rfgrasp_bt.planning import CameraModel, GBSPPlanner, ObstacleBox, PlanResult

__all__ = ["RFVisualServo", "ExplorationDone", "seen_prefix", "seen_route", "shared_map", "termination_met"]

#: When a plan holds still the tool is lifted this much (m, up to the ceiling) before replanning, at
#: most this many times per search.
_BACK_OFF_LIFT = 0.10
_BACK_OFF_CEILING = 0.65
_MAX_BACK_OFFS = 3
#: Ticks a waypoint may take before the servo stops and replans from where the arm is (blocked motion).
_WAYPOINT_TICKS = 60
#: A motion is blocked (pressing on something the map or the plan missed) when no joint turned more
#: than this (rad) over this long (s) before it settled: the arm stops and goes back to where that
#: motion started, then observes and replans.
_BLOCKED_TURN = 0.01
_BLOCKED_SECONDS = 0.5
#: A search has stalled when the camera stayed within this radius (m) over this many replans.
_STALL_RADIUS = 0.05
_STALL_REPLANS = 4
#: Moves to a reachable view of the tag per search (stalls, plans that hold still), and the viewpoints
#: tried for one (IK only: a few milliseconds each).
_MAX_RESEEDS = 4
_RESEED_CANDIDATES = 60
_RESEED_MIN_TOOL_HEIGHT = 0.08
#: A reseed skips views within this distance (m) of one whose route was blocked, and views whose camera
#: or tool point comes closer than _RESEED_CLEARANCE (m) to a mapped box.
_BLOCKED_VIEW_RADIUS = 0.10
_RESEED_CLEARANCE = 0.05
#: Ticks one straight leg of the move to the seed's viewpoint may take.
_ROUTE_LEG_TICKS = 160
#: A plan's waypoint may take the gripper and camera at most this much (m) deeper into space no frame has seen
#: (:meth:`WorkspaceMap.unseen_depth`) than they are where the arm stands; the plan is executed up to there.
_UNSEEN_SLACK = 0.02
#: The spheres of the tool end that the unseen-space check follows.
_TOOL_END_SPHERES = ("flange", "gripper_body", "fingertips", "camera")
#: The run's exploration travel: the metric the evaluation judges the budget by, and the budget's meter.
EXPLORATION_DISTANCE = "exploration_distance"


def shared_map(ctx: SkillContext) -> WorkspaceMap:
    """The run's one workspace map (shared with grasping)."""
    from rfgrasp_bt.perception import WorkspaceMap

    return ctx.resource("workspace_map", WorkspaceMap)


def termination_met(
    ctx: SkillContext, frame: CameraFrame, tag: TagEstimate | None, rf_bias: bool, config: ServoingConfig
) -> tuple[bool, str]:
    """Eq. (2) at the tag estimate (RF on) or the baseline's green-pixel test (RF off), and why."""
    if rf_bias:
        if tag is None:
            return False, "no tag estimate"
        result = shared_map(ctx).termination(tag.position, config)
        why = f"trace(Sigma^1)={result.trace:.4f}, visible fraction={result.visible_fraction:.2f}"
        return result.done, (f"eq. (2) met by {result.criterion}: " if result.done else "") + why
    green = count_green_pixels(frame)
    return green > config.baseline_green_pixels, f"{green} green pixels (need > {config.baseline_green_pixels})"


def _clear_of(boxes: list[ObstacleBox], points: list[np.ndarray], clearance: float) -> bool:
    """Whether every point stays ``clearance`` (m) outside every box (the planner's L-infinity measure)."""
    return all(box.distance(point) > clearance for box in boxes for point in points)


def seen_prefix(world_map: WorkspaceMap, q: np.ndarray, waypoints: list[np.ndarray], arm: ArmModel) -> list[np.ndarray]:
    """The waypoints up to the first that takes the gripper or camera deeper into space no frame has seen than
    they are at joints ``q`` (by more than :data:`_UNSEEN_SLACK`; :meth:`WorkspaceMap.unseen_depth`).

    The planner plans around the boxes the map holds, and a box no frame saw is not among them (paper
    M4N13/25: the palm into a 20 cm box beside the camera's view). Executed up to there, the next frame shows
    what stands beyond.
    """
    spheres = tuple(s for s in arm_spheres(arm) if s.name in _TOOL_END_SPHERES)
    radii = np.array([s.radius for s in spheres])
    base = WORKSPACE.base_pose()
    allowed = np.maximum(world_map.unseen_depth(sphere_centres(q, base, arm, spheres), radii), 0.0) + _UNSEEN_SLACK
    for k, waypoint in enumerate(waypoints):
        if np.any(world_map.unseen_depth(sphere_centres(np.asarray(waypoint), base, arm, spheres), radii) > allowed):
            return waypoints[:k]
    return waypoints


def seen_route(world_map: WorkspaceMap, robot: Robot, route: list[np.ndarray], arm: ArmModel) -> list[np.ndarray]:
    """A route of straight tool legs (poses, from where the tool is) up to the first of its IK samples
    (:func:`~rfgrasp_bt.motion.links.way_samples`, as :func:`~rfgrasp_bt.motion.way_clear` checks them) that
    :func:`seen_prefix` stops at: the route ends there, at that leg's last sample before it; the route itself where
    none does, or where the very first sample does on a straight leg; [] where it does on a joint move. A reseed's
    way to a view of the tag, planned over the mapped boxes, goes down into space no frame saw as a plan would (paper
    M5N15 seed 72: the last leg down to the view put a finger on a box no frame had seen, six times); the next frame
    shows what stands there.
    """
    samples = list(way_samples(robot, route))
    kept = len(seen_prefix(world_map, robot.joint_positions(), [q for _, _, q in samples], arm))
    if kept == len(samples):
        return route
    if kept == 0:
        # Where its very first steps go deeper into unseen space there is no shorter way: a route that starts with a
        # straight line is taken whole (stress multi_pile seed 452: from a start with one frame in the map every
        # route did, and the search stalled out); one that starts with a joint move, which swings the tool end
        # through space far off the line, is not (stress single_target 759: the fingers 13 cm deep in unseen space,
        # on a box).
        return route if samples[0][1] is not None else []
    leg, pose, _ = samples[kept - 1]
    return route[:leg] if pose is None else [*route[:leg], pose]  # a joint move is taken whole or not at all


def run_planner(ctx: SkillContext, camera: CameraModel, horizon: int) -> GBSPPlanner:
    """The run's planner for this camera and horizon: its solvers (about 1 s to build per problem shape) serve
    every search of the run, and a new run starts with fresh ones, so that a run does not depend on what its
    process solved before (the casadi problems themselves are shared per process)."""
    from rfgrasp_bt.planning import GBSPPlanner, PlannerConfig

    return ctx.resource(
        f"gbsp_planner/{horizon}/{camera!r}", lambda: GBSPPlanner(PlannerConfig(horizon=horizon), camera)
    )


@register_skill
class RFVisualServo(Skill):
    """Explore with the wrist camera until the target's surroundings are seen (eq. (2)).

    RUNNING while exploring; SUCCESS when the termination test holds; FAILURE past the exploration
    budget (tool-tip travel while exploring, over all the run's searches: a retried search does not
    get a fresh budget), past ``max_replans``, without a tag estimate when RF is on, or when the
    planner still holds still after three back-offs (lifts of the tool). A waypoint the arm cannot
    reach in 3 s (blocked) is dropped and replanned.
    """

    NAME = "rf_visual_servo"
    PORTS = {
        "target": InputPort(TagEstimate, None, doc="RF estimate of the target tag, e.g. {target_estimate}"),
        "rf_bias": InputPort(bool, True, doc="RF-biased cost and seed (false: the unbiased colour baseline)"),
        "budget": InputPort(
            float,
            ServoingConfig.exploration_budget,
            doc="exploration budget: tool travel while exploring, summed over every search of the run (m)",
        ),
        "horizon": InputPort(int, 10, doc="planning horizon T (steps)"),
        "execute_steps": InputPort(int, 3, doc="plan steps executed before the next frame and replan"),
        "max_replans": InputPort(int, 100, doc="give up after this many replans without meeting the criterion"),
    }
    PRELOAD = (
        "rfgrasp_bt.perception.workspace_map",
        "rfgrasp_bt.planning.gbsp",
        "rfgrasp_bt.planning.obstacles",
        "rfgrasp_bt.planning.seed",
        "rfgrasp_bt.planning.viz",
    )

    @property
    def estimate(self) -> TagEstimate | None:
        """The tag estimate the servo plans and tests eq. (2) with: all RF reads so far, fused."""
        return getattr(self, "_tag", None)

    def initialise(self) -> None:
        self._phase = "observe"
        self._queue: list[np.ndarray] = []
        self._tag: TagEstimate | None = self.get("target")
        self._reads: list[TagEstimate] = [] if self._tag is None else [self._tag]
        self._distance = 0.0
        self._last_tip = self.ctx.robot.tool_pose()[:3, 3].copy()
        self._steps_done = 0
        self._executed: int | None = None
        self._back_offs = 0
        self._reseeds = 0
        self._camera_path: list[np.ndarray] = []
        self._planner: GBSPPlanner | None = None
        self._frame: CameraFrame | None = None
        self._move_ticks = 0
        self._replans = 0
        self._recent_cameras: list[np.ndarray] = []
        self._route: list[np.ndarray] = []
        self._job: Future[PlanResult] | None = None
        self._segment_start = self.ctx.robot.joint_positions().copy()
        self._joint_track: list[np.ndarray] = []
        self._bridge: np.ndarray | None = None
        self._retreats_in_row = 0
        self._waypoint_pending = False
        self._reseed_view: np.ndarray | None = None
        self._blocked_views: list[np.ndarray] = []

    def update(self) -> Status:
        tip = self.ctx.robot.tool_pose()[:3, 3]
        step = float(np.linalg.norm(tip - self._last_tip))
        self._distance += step
        self._last_tip = tip.copy()
        self.ctx.metrics.add(EXPLORATION_DISTANCE, step)
        rf_bias = bool(self.get("rf_bias"))
        if rf_bias and self._tag is None:
            self.feedback_message = "rf_visual_servo with rf_bias needs a target tag estimate"
            return Status.FAILURE
        if rf_bias and (off := self._off_the_table()):
            self.ctx.robot.stop()
            self.feedback_message = off
            return Status.FAILURE
        budget = float(self.get("budget"))
        spent = self.ctx.metrics.as_dict()[EXPLORATION_DISTANCE]
        if spent > budget:
            self.ctx.robot.stop()
            self.feedback_message = (
                f"exploration budget {budget:.2f} m spent ({spent:.2f} m over the run, {self._distance:.2f} m "
                f"in this search, {self._replans} replans)"
            )
            return Status.FAILURE
        if self._phase == "move":
            return self._move()
        if self._phase == "retreat":
            return self._await_retreat()
        if self._phase == "reseed":
            return self._follow_route()
        if self._phase == "observe":
            return self._observe(rf_bias)
        if self._phase == "planning":
            return self._await_plan()
        return self._plan(rf_bias)

    # Phases ---------------------------------------------------------------------------------------

    def _observe(self, rf_bias: bool) -> Status:
        frame = self.ctx.capture()
        self._frame = frame
        world_map = shared_map(self.ctx)
        world_map.integrate(frame)
        self._camera_path.append(frame.T_world_camera[:3, 3].copy())
        from rfgrasp_bt.planning.viz import log_executed

        log_executed(self.ctx.logger, self._camera_path)
        if rf_bias:
            estimate = self.ctx.rfid.locate(self._tag.epc)
            if estimate is not None:  # the tag is static while the camera explores: fuse every read
                self._reads.append(estimate)
                self._tag = fuse_reads(self._reads)
        done, why = termination_met(self.ctx, frame, self._tag, rf_bias, ServoingConfig())
        if done:
            self.feedback_message = f"explored {self._distance:.2f} m: {why}"
            return Status.SUCCESS
        if self._replans >= int(self.get("max_replans")):
            self.feedback_message = f"criterion not met after {self._replans} replans ({why})"
            return Status.FAILURE
        self.feedback_message = f"exploring ({self._distance:.2f} m): {why}"
        self._recent_cameras = [*self._recent_cameras, frame.T_world_camera[:3, 3].copy()][-_STALL_REPLANS:]
        if rf_bias and (self._stalled() or self._retreats_in_row >= 2):
            return self._reseed()
        self._phase = "plan"
        return Status.RUNNING

    def _off_the_table(self) -> str:
        """Why the tag cannot be searched for (its estimate lies off the mapped table), or ''.

        A tag that fell off the table (an item slipped out of the jaws during a carry) gives a view
        the arm never reaches: searching for it would only spend the run's exploration budget. The
        estimate must lie beyond the table's edge by its 3-sigma spread plus 5 cm to count as off.
        """
        assert self._tag is not None
        workspace = shared_map(self.ctx).workspace
        slack = 0.05 + 3.0 * float(self._tag.std[:2].max())
        x, y = (float(v) for v in self._tag.position[:2])
        (x0, x1), (y0, y1) = workspace.x_range, workspace.y_range
        if x0 - slack <= x <= x1 + slack and y0 - slack <= y <= y1 + slack:
            return ""
        return (
            f"the tag's estimate ({x:.2f}, {y:.2f}) lies off the table (x {x0:.2f}..{x1:.2f}, y {y0:.2f}..{y1:.2f} m, "
            f"{100 * slack:.0f} cm slack): no view of it to search for"
        )

    def _stalled(self) -> bool:
        cameras = np.array(self._recent_cameras)
        spread = np.linalg.norm(cameras - cameras.mean(axis=0), axis=1).max()
        return len(cameras) == _STALL_REPLANS and float(spread) < _STALL_RADIUS

    def _reseed(self) -> Status:
        """The search stalled: take the camera over the boxes to a view of the tag the arm can reach, then replan.

        The viewpoints of :func:`~rfgrasp_bt.planning.ranked_viewpoints` are tried in order (clear
        sight of the tag first, nearest first); the first one whose tool pose has an IK solution, and whose
        route over the tops of the mapped boxes keeps the whole arm (its collision spheres) clear of the mapped
        voxels too (:func:`~rfgrasp_bt.motion.way_clear`), is the goal.
        """
        if self._reseeds >= _MAX_RESEEDS:
            self._phase = "plan"
            return Status.RUNNING
        from rfgrasp_bt.planning import fit_boxes, over_the_top, pedestal_box, ranked_viewpoints

        world_map, planner, robot = shared_map(self.ctx), self._planner, self.ctx.robot
        boxes = [*fit_boxes(world_map.occupied_points(), world_map.voxel_size), pedestal_box()]
        camera = robot.camera_pose()
        camera_to_tool = np.linalg.inv(planner.arm.flange_to_camera) @ planner.arm.flange_to_tool
        self._reseeds += 1
        self._recent_cameras, self._queue, self._executed, self._bridge = [], [], None, None
        self._retreats_in_row = 0
        self.ctx.metrics.add("servo_reseeds")
        elbow_up = functools.partial(planner.keeps_elbow_up, q_start=robot.joint_positions().copy())
        for goal in ranked_viewpoints(self._tag.position, camera, boxes, base=planner.base)[:_RESEED_CANDIDATES]:
            tool_goal = goal @ camera_to_tool
            if tool_goal[2, 3] < _RESEED_MIN_TOOL_HEIGHT or robot.solve_ik(tool_goal) is None:
                continue
            if any(np.linalg.norm(goal[:3, 3] - blocked) < _BLOCKED_VIEW_RADIUS for blocked in self._blocked_views):
                continue
            if not _clear_of(boxes, [goal[:3, 3], tool_goal[:3, 3]], _RESEED_CLEARANCE):
                continue  # the view itself would put the camera or the gripper into a box
            route = []
            for corner in [*over_the_top(camera[:3, 3], goal[:3, 3], self._tag.position, boxes), goal[:3, 3]]:
                pose = goal.copy()
                pose[:3, 3] = corner
                route.append(pose @ camera_to_tool)
            if not way_clear(robot, world_map.obstacle_distance, route, prefixes=ALL_SPHERES, joints_allowed=elbow_up):
                continue  # the route clears the boxes with the camera, not with the forearm (paper M5N15/23)
            seen = seen_route(world_map, robot, route, planner.arm)
            if not seen:
                continue  # it starts with a joint move into space no frame saw
            self._reseed_view, self._route = goal[:3, 3].copy(), seen
            where = np.round(goal[:3, 3], 2).tolist()
            self.feedback_message = f"search stalled: moving the camera to a view of the tag at {where}"
            if seen is not route:  # cut short (seen_route hands back the route itself when it keeps it whole)
                self.ctx.metrics.add("servo_unseen_stops")
                self.feedback_message += ", as far as what the camera has seen"
            self._phase = "reseed"
            return self._next_leg()
        self.feedback_message = "search stalled and no view of the tag is reachable: replanning"
        self._phase = "plan"
        return Status.RUNNING

    def _follow_route(self) -> Status:
        self._move_ticks += 1
        if not self.ctx.robot.motion_done():
            if self._blocked():
                return self._retreat()
            if self._move_ticks <= _ROUTE_LEG_TICKS:
                return Status.RUNNING
        return self._next_leg()

    def _commanded(self, start: np.ndarray, waypoint: bool = False) -> None:
        """A motion was just commanded from the joints ``start`` (where a blocked one goes back to);
        ``waypoint``: it is a plan's waypoint, whose arrival shows the arm moving freely again."""
        self._segment_start = start
        self._move_ticks = 0
        self._joint_track = []
        self._waypoint_pending = waypoint

    def _blocked(self) -> bool:
        """Whether the pending motion has stopped short: no joint turned more than :data:`_BLOCKED_TURN`
        over the last :data:`_BLOCKED_SECONDS`."""
        q = self.ctx.robot.joint_positions()
        self._joint_track.append(np.array(q, dtype=float))
        window = max(1, round(_BLOCKED_SECONDS / self.ctx.world.control_period))
        if len(self._joint_track) <= window:
            return False
        return float(np.max(np.abs(self._joint_track[-1] - self._joint_track[-1 - window]))) < _BLOCKED_TURN

    def _retreat(self) -> Status:
        """The arm presses on something: stop, go back to where this motion started, then replan."""
        robot = self.ctx.robot
        robot.stop()
        self.ctx.metrics.add("servo_blocked_moves")
        self._retreats_in_row += 1
        self._waypoint_pending = False
        if self._phase == "reseed" and self._reseed_view is not None:
            self._blocked_views.append(self._reseed_view)
        self._queue.clear()
        self._route, self._bridge = [], None
        robot.command_joints(self._segment_start)
        self._move_ticks = 0
        self.feedback_message = "a motion was blocked: backing away to replan"
        self._phase = "retreat"
        return Status.RUNNING

    def _await_retreat(self) -> Status:
        self._move_ticks += 1
        if not self.ctx.robot.motion_done() and self._move_ticks <= _WAYPOINT_TICKS:
            return Status.RUNNING
        self.ctx.robot.stop()
        self._phase = "observe"
        return Status.RUNNING

    def _next_leg(self) -> Status:
        """Command the route's next straight leg (joint space where the line has no IK); observe when done."""
        robot = self.ctx.robot
        while self._route:
            pose = self._route.pop(0)
            start = robot.joint_positions().copy()
            if move_straight_or_joint(robot, pose):
                self._commanded(start)
                return Status.RUNNING
        if not robot.motion_done():
            robot.stop()
        self._phase = "observe"
        return Status.RUNNING

    def _plan(self, rf_bias: bool) -> Status:
        from rfgrasp_bt.planning import CameraModel, fit_boxes, pedestal_box

        world_map = shared_map(self.ctx)
        frame = self._frame
        camera = CameraModel.from_intrinsics(frame.intrinsics, frame.width, frame.height, frame.depth_range)
        tag = self._tag if rf_bias else None
        regions = world_map.occluded_regions(None if tag is None else tag.position)
        boxes = [*fit_boxes(world_map.occupied_points(), world_map.voxel_size), pedestal_box()]
        q = self.ctx.robot.joint_positions()
        executed = self._executed
        if self._bridge is not None:
            q, self._bridge = self._bridge, None
            start = self.ctx.robot.joint_positions().copy()
            self.ctx.robot.command_joints(q)
            self._commanded(start, waypoint=True)
            executed = None if executed is None else executed + 1
            self._steps_done += 1
        options = {"rf_bias": rf_bias, "elapsed_steps": self._steps_done, "executed_steps": executed}
        if self._planner is None:  # this search's first plan: nothing to warm-start from
            self._planner = run_planner(self.ctx, camera, int(self.get("horizon")))
            self._planner.forget_plan()
        self._job = self.ctx.compute(self._planner.plan, q, regions, tag, boxes, **options)
        self._job_shape = (q, len(regions), len(boxes))
        self._phase = "planning"
        return self._await_plan()

    def _await_plan(self) -> Status:
        """RUNNING until the solve is done (real-time: in the worker); then its plan replaces the old one."""
        assert self._job is not None
        if not self._job.done():
            self.feedback_message = "planning (in the worker)"
            return Status.RUNNING
        job, self._job = self._job, None
        result = job.result()  # a solver error: this node's FAILURE
        return self._start_plan(result, *self._job_shape)

    def _start_plan(self, result: PlanResult, q: np.ndarray, regions: int, boxes: int) -> Status:
        self._replans += 1
        self._report(result, regions, boxes)
        planned = max(1, min(int(self.get("execute_steps")), result.horizon))
        waypoints = [w for w in result.joint_trajectory[1 : planned + 1]]
        self._queue = seen_prefix(shared_map(self.ctx), q, waypoints, self._planner.arm)
        if not self._queue:
            self.ctx.metrics.add("servo_unseen_stops")
            return self._back_off(result)
        n = len(self._queue)
        self._executed = n
        self._steps_done += n
        if self.ctx.realtime and n == planned and n < result.horizon:
            self._bridge = np.array(result.joint_trajectory[n + 1])
        if np.max(np.abs(self._queue[-1] - q)) < 1e-3:
            return self._back_off(result)
        self._phase = "move"
        return self._move()

    def _back_off(self, result: PlanResult) -> Status:
        """The plan holds still (a local minimum near obstacles): lift the tool straight up and replan.

        The lift is a plain Cartesian move away from the clutter below, outside the planner's
        constraints; after ``_MAX_BACK_OFFS`` of them the servo gives up.
        """
        if self._tag is not None and bool(self.get("rf_bias")) and self._reseeds < _MAX_RESEEDS:
            return self._reseed()
        if self._back_offs >= _MAX_BACK_OFFS:
            self.feedback_message = f"planner holds still after {self._back_offs} back-offs: {result.message}"
            return Status.FAILURE
        lifted = self.ctx.robot.tool_pose().copy()
        lifted[2, 3] = min(lifted[2, 3] + _BACK_OFF_LIFT, _BACK_OFF_CEILING)
        start = self.ctx.robot.joint_positions().copy()
        if not self.ctx.robot.command_tool_pose(lifted, linear=True):
            self.feedback_message = f"planner holds still and the tool cannot lift: {result.message}"
            return Status.FAILURE
        self._back_offs += 1
        self.ctx.metrics.add("servo_back_offs")
        self._queue, self._executed, self._bridge = [], None, None
        self._commanded(start)
        self._phase = "move"
        return Status.RUNNING

    def _move(self) -> Status:
        robot = self.ctx.robot
        self._move_ticks += 1
        if not robot.motion_done():
            if self._blocked():
                return self._retreat()
            if self._move_ticks <= _WAYPOINT_TICKS:
                return Status.RUNNING
            robot.stop()  # slow, not blocked (an arm tracking a load): replan from where it is
            self._queue.clear()
        elif self._waypoint_pending:  # a waypoint reached: the arm is moving freely again
            self._retreats_in_row = 0
        self._waypoint_pending = False
        if self._queue:
            start = robot.joint_positions().copy()
            robot.command_joints(self._queue.pop(0))
            self._commanded(start, waypoint=True)
            return Status.RUNNING
        self._phase = "observe"
        return Status.RUNNING

    def _report(self, result: PlanResult, regions: int, boxes: int) -> None:
        metrics = self.ctx.metrics
        metrics.add("replans")
        metrics.add("planning_time", result.solve_time)
        if result.used_fallback:
            metrics.add("planner_fallbacks")
        from rfgrasp_bt.planning.viz import log_plan

        log_plan(self.ctx.logger, result, self._planner.camera, self._planner.base, self._planner.arm)
        self.feedback_message = (
            f"replanned over {regions} regions, {boxes} boxes in {result.solve_time * 1e3:.0f} ms: {result.message}"
        )

    def terminate(self, new_status: Status) -> None:
        job = getattr(self, "_job", None)
        if job is not None:  # halted while the worker plans: its plan is dropped
            job.cancel()
            self._job = None
        if self.halted(new_status) and getattr(self, "_phase", None) in ("move", "retreat", "reseed", "planning"):
            self.ctx.robot.stop()


@register_skill
class ExplorationDone(Skill):
    """Condition: SUCCESS when the termination test holds for a fresh frame, FAILURE otherwise.

    Fuses the frame into the shared map first (one bounded capture), then tests eq. (2) at the tag
    estimate (RF on) or the baseline's green-pixel count (RF off).
    """

    NAME = "exploration_done"
    CONDITION = True
    PORTS = {
        "target": InputPort(TagEstimate, None, doc="RF estimate of the target tag, e.g. {target_estimate}"),
        "rf_bias": InputPort(bool, True, doc="eq. (2) at the tag (false: more than 100 green pixels)"),
    }

    def update(self) -> Status:
        frame = self.ctx.capture()
        shared_map(self.ctx).integrate(frame)
        done, why = termination_met(self.ctx, frame, self.get("target"), bool(self.get("rf_bias")), ServoingConfig())
        self.feedback_message = why
        return Status.SUCCESS if done else Status.FAILURE

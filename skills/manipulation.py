"""Pick-and-place skills that task trees compose: go home, set an item aside, place it in a bin, remove a cover.

Every motion is a short script of steps (top-down tool poses, gripper commands, pauses) run by
:class:`MotionScript`: one command at a time, the next issued when the robot reports the last one
settled, so ``update()`` never blocks. Moves are straight Cartesian lines (vertical near objects,
level at :data:`CARRY_HEIGHT`, above every occluder of the scenarios, when carrying, in segments
round the robot's base axis where the direct line would pass over it: :func:`carry_waypoints`);
joint-space moves only where a line has no IK solution all along.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.grasping.primitive import OPEN as GRIPPER_OPEN
from rfgrasp_bt.grasping.primitive import top_down_pose
from rfgrasp_bt.interfaces import CameraFrame, Place, Robot, TagEstimate
from rfgrasp_bt.registry import register_skill
from rfgrasp_bt.skill import InputPort, Skill, SkillContext, Status

from .rfid import TagReadings, tag_follows_tool

if TYPE_CHECKING:  # scipy and rerun are imported when a skill runs, not when it is registered
    from rfgrasp_bt.perception.heightmap import HeightMaps

__all__ = [
    "CARRY_HEIGHT",
    "MIN_CARRY_RADIUS",
    "ToolMove",
    "GripperMove",
    "Pause",
    "MotionScript",
    "carry_waypoints",
    "release_steps",
    "TopSurfaceGrasp",
    "find_top_surface_grasp",
    "free_spot_near",
    "set_aside_spot",
    "choose_set_aside_spot",
    "MoveHome",
    "SetAside",
    "PlaceInBin",
    "RemoveCover",
]

#: Tool height (m above the table top) for carrying items between places: clears every occluder.
CARRY_HEIGHT = 0.38
#: Carries keep the tool this far (m, horizontally) from the robot's base axis.
MIN_CARRY_RADIUS = 0.30
#: Largest bearing change (rad) of one straight segment of a carry around the base.
ARC_STEP = 0.35
#: A jaw opening below this after closing means the fingers met: nothing is held.
HOLDING_THRESHOLD = 0.003
#: Ticks (at the world's control period) one motion step may take before the script gives up.
MAX_STEP_TICKS = 400


@dataclass(frozen=True)
class ToolMove:
    """Move the tool to a top-down pose; ``linear`` for straight Cartesian lines near objects."""

    position: tuple[float, float, float]
    yaw: float = 0.0
    linear: bool = False
    label: str = "move"
    #: A descent onto clutter may stall: after this many ticks stop where the tool is and carry on.
    give_up_ticks: int | None = None
    #: When the straight line has no IK solution all along (near the base), move in joint space instead.
    joint_fallback: bool = False


@dataclass(frozen=True)
class GripperMove:
    opening: float
    label: str = "gripper"
    #: Closing on an item may never settle exactly: after this many ticks carry on.
    give_up_ticks: int | None = None


@dataclass(frozen=True)
class Pause:
    """Hold still for some ticks (a released item falls and settles)."""

    ticks: int
    label: str = "pause"


Step = ToolMove | GripperMove | Pause


class MotionScript:
    """Runs motion steps one after another without blocking: call :meth:`advance` once per tick.

    With ``holding_until`` (a step's label), the script carries an item up to that step: it fails as
    soon as the jaws close on nothing, rather than finishing the motion with empty hands.
    """

    def __init__(self, robot: Robot, steps: list[Step], holding_until: str | None = None) -> None:
        self.robot = robot
        self.steps = list(steps)
        self.index = 0
        self.error = ""
        self._started = False
        self._ticks = 0
        labels = [step.label for step in self.steps]
        self._holding_steps = labels.index(holding_until) if holding_until in labels else 0

    @property
    def current(self) -> str:
        return self.steps[self.index].label if self.index < len(self.steps) else "done"

    def advance(self) -> Status:
        """RUNNING while steps remain, SUCCESS when all are done, FAILURE (with :attr:`error`) when one fails."""
        while self.index < len(self.steps):
            step = self.steps[self.index]
            if self.index < self._holding_steps and self.robot.gripper_opening() < HOLDING_THRESHOLD:
                self.error = f"the held item slipped out of the jaws during '{step.label}'"
                return Status.FAILURE
            if not self._started:
                if not self._start(step):
                    return Status.FAILURE
                self._started, self._ticks = True, 0
                return Status.RUNNING
            self._ticks += 1
            done = self._ticks >= step.ticks if isinstance(step, Pause) else self.robot.motion_done()
            give_up = None if isinstance(step, Pause) else step.give_up_ticks
            if not done and give_up is not None and self._ticks >= give_up:
                self.robot.stop()
                done = True
            if not done:
                if self._ticks > MAX_STEP_TICKS:
                    self.error = f"step '{step.label}' did not settle within {MAX_STEP_TICKS} ticks"
                    return Status.FAILURE
                return Status.RUNNING
            self.index += 1
            self._started = False
        return Status.SUCCESS

    def _start(self, step: Step) -> bool:
        if isinstance(step, ToolMove):
            pose = top_down_pose(step.position, step.yaw)
            moving = self.robot.command_tool_pose(pose, linear=step.linear)
            if not moving and step.linear and step.joint_fallback:
                moving = self.robot.command_tool_pose(pose, linear=False)
            if not moving:
                x, y, z = step.position
                self.error = f"step '{step.label}': no IK solution for the tool at ({x:.2f}, {y:.2f}, {z:.2f})"
                return False
        elif isinstance(step, GripperMove):
            self.robot.command_gripper(step.opening)
        return True


def lift_steps(robot: Robot, label: str = "lift") -> list[Step]:
    """Straight up from where the tool is to the carry height."""
    x, y, z = robot.tool_pose()[:3, 3]
    return [ToolMove((float(x), float(y), max(float(z), CARRY_HEIGHT)), _tool_yaw(robot), linear=True, label=label)]


def carry_waypoints(
    start_xy: np.ndarray, goal_xy: np.ndarray, base_xy: np.ndarray, min_radius: float = MIN_CARRY_RADIUS
) -> list[np.ndarray]:
    """Level waypoints (x, y) from ``start_xy`` to ``goal_xy`` that keep ``min_radius`` from the robot's base.

    The straight line when it stays clear; otherwise an arc about the base axis (bearing and radius
    interpolated, the radius never under ``min_radius``), in segments of at most ``ARC_STEP`` rad, the
    shorter way round. Near the base axis a top-down tool has no IK solution, and a joint-space
    detour there swings the arm fast enough to fling a held item.
    """
    start, goal, base = (np.asarray(v, dtype=float)[:2] for v in (start_xy, goal_xy, base_xy))
    span = goal - start
    t = float(np.clip(np.dot(base - start, span) / max(float(np.dot(span, span)), 1e-12), 0.0, 1.0))
    if float(np.linalg.norm(start + t * span - base)) >= min_radius:
        return [goal]
    r0, r1 = float(np.linalg.norm(start - base)), float(np.linalg.norm(goal - base))
    a0 = math.atan2(start[1] - base[1], start[0] - base[0])
    sweep = math.remainder(math.atan2(goal[1] - base[1], goal[0] - base[0]) - a0, 2 * math.pi)
    count = max(1, math.ceil(abs(sweep) / ARC_STEP))
    waypoints = []
    for k in range(1, count):
        f = k / count
        radius, bearing = max(min_radius, (1 - f) * r0 + f * r1), a0 + f * sweep
        waypoints.append(base + radius * np.array([math.cos(bearing), math.sin(bearing)]))
    return [*waypoints, goal]


def release_steps(robot: Robot, spot: np.ndarray, release_height: float, settle_ticks: int) -> list[Step]:
    """Lift, carry to above ``spot`` at carry height, lower to ``release_height``, open, settle, retreat."""
    x, y = float(spot[0]), float(spot[1])
    yaw = _tool_yaw(robot)
    route = carry_waypoints(robot.tool_pose()[:2, 3], np.array([x, y]), np.array(WORKSPACE.robot_base[:2]))
    return [
        *lift_steps(robot),
        # Straight, steady segments at carry height: a joint-space move would fling the item out.
        *(
            ToolMove((float(wx), float(wy), CARRY_HEIGHT), yaw, linear=True, label="carry", joint_fallback=True)
            for wx, wy in route
        ),
        # Lowering onto what is already there may stall: the jaws then open where the tool stopped.
        ToolMove((x, y, release_height), yaw, linear=True, label="lower", give_up_ticks=settle_ticks * 6),
        GripperMove(GRIPPER_OPEN, label="release"),
        Pause(settle_ticks, label="settle"),
        ToolMove((x, y, CARRY_HEIGHT), yaw, linear=True, label="retreat"),
    ]


def _tool_yaw(robot: Robot) -> float:
    x_axis = robot.tool_pose()[:3, 0]
    return math.atan2(float(x_axis[1]), float(x_axis[0]))


def _settle_ticks(period: float, seconds: float = 0.6) -> int:
    return max(1, math.ceil(seconds / max(period, 1e-3)))


#: Where successive items go in a place, as fractions of its half extents: spread out, not stacked.
_SPREAD = ((0.0, 0.0), (0.45, 0.45), (-0.45, -0.45), (0.45, -0.45), (-0.45, 0.45), (0.0, 0.5), (0.0, -0.5))


def _spread(place: Place, count: int) -> np.ndarray:
    dx, dy = _SPREAD[count % len(_SPREAD)]
    return place.center + np.array([dx * place.half_extents[0], dy * place.half_extents[1], 0.0])


#: A free spot must be this far (m) from the target, and flat table over a square of twice this half side.
NEARBY_CLEARANCE = 0.16
NEARBY_HALF_SIDE = 0.06


def free_spot_near(
    maps: HeightMaps, target: np.ndarray, places: dict[str, Place], tool_xy: np.ndarray
) -> np.ndarray | None:
    """The free table spot closest to the tool on rings around the target: seen, flat, no place, in reach.

    Putting a wrong item down near the work instead of in a distant set-aside area saves travel (each
    cover or pile item would otherwise cost a round trip); the spot keeps ``NEARBY_CLEARANCE`` from the
    target and must have been seen empty (height below 1 cm over the whole square).
    """
    half = int(round(NEARBY_HALF_SIDE / maps.resolution))
    base = np.array(WORKSPACE.robot_base[:2])
    best, best_distance = None, float("inf")
    for radius in (NEARBY_CLEARANCE, NEARBY_CLEARANCE + 0.06, NEARBY_CLEARANCE + 0.12):
        for angle in np.linspace(0.0, 2 * math.pi, 24, endpoint=False):
            xy = np.asarray(target)[:2] + radius * np.array([math.cos(angle), math.sin(angle)])
            inside = WORKSPACE.x_range[0] + 0.08 <= xy[0] <= WORKSPACE.x_range[1] - 0.08 and (
                WORKSPACE.y_range[0] + 0.08 <= xy[1] <= WORKSPACE.y_range[1] - 0.08
            )
            if not inside or not 0.25 <= float(np.linalg.norm(xy - base)) <= 0.70:
                continue
            if any(np.all(np.abs(xy - p.center[:2]) <= p.half_extents[:2] + 0.06) for p in places.values()):
                continue
            r, c = maps.world_to_pixel(xy)
            rows, cols = slice(max(r - half, 0), r + half + 1), slice(max(c - half, 0), c + half + 1)
            patch_seen = maps.observed[rows, cols]
            if patch_seen.size < (2 * half + 1) ** 2 or not patch_seen.all():
                continue
            if float(maps.height[rows, cols].max()) > 0.01:
                continue
            distance = float(np.linalg.norm(xy - tool_xy))
            if distance < best_distance:
                best, best_distance = np.array([xy[0], xy[1], 0.0]), distance
    return best


def set_aside_spot(places: dict[str, Place], name: str, away_from: np.ndarray | None, count: int) -> np.ndarray:
    """Where to put an item down: the named place (items spread along it), else a table margin far from the task.

    The fallback picks, of four spots on the table's left and right margins, the one farthest from
    ``away_from`` (the target's estimate), so a set-aside item never lands back on the target region.
    """
    if name in places:
        return _spread(places[name], count)
    margin_y = WORKSPACE.y_range[1] - 0.08
    candidates = np.array(
        [[0.05, margin_y, 0.0], [0.05, -margin_y, 0.0], [0.25, margin_y, 0.0], [0.25, -margin_y, 0.0]]
    )
    if away_from is None:
        return candidates[count % len(candidates)]
    distance = np.linalg.norm(candidates[:, :2] - np.asarray(away_from)[:2], axis=1)
    return candidates[int(np.argmax(distance))]


@dataclass(frozen=True)
class TopSurfaceGrasp:
    """A top-down grasp on the highest surface near a point: where, how high, and the jaw yaw."""

    position: np.ndarray  # (3,) top of the surface
    yaw: float
    points: int


def _world_points(frame: CameraFrame) -> np.ndarray:
    from rfgrasp_bt.perception.heightmap import world_image

    points, valid = world_image(frame)
    return points[valid].astype(np.float64)


def _highest_patch(points: np.ndarray, top_z: float) -> np.ndarray:
    """One connected surface of the top points: two ridges side by side are two grasps, not one between them.

    Of the patches (points linked within 1 cm in xy) that reach the top height, the largest.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(points[:, :2]).query_pairs(r=0.01, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points)))
    _, labels = connected_components(graph, directed=False)
    best, best_size = -1, 0
    for label in np.unique(labels):
        members = labels == label
        if points[members, 2].max() >= top_z - 0.005 and members.sum() > best_size:
            best, best_size = int(label), int(members.sum())
    return points[labels == best]


def find_top_surface_grasp(frame: CameraFrame, center: np.ndarray, radius: float) -> TopSurfaceGrasp | None:
    """The highest surface within ``radius`` (xy) of ``center`` seen in a depth frame, and a jaw yaw across it.

    Whatever lies on top of the target region (a cover, an item of the pile) is what must come off
    first. The jaws close across the short side of that top surface (its principal axes in xy).
    """
    points = _world_points(frame)
    near = np.linalg.norm(points[:, :2] - np.asarray(center)[:2], axis=1) <= radius
    points = points[near & (points[:, 2] > 0.008)]
    if len(points) < 10:
        return None
    top_z = float(np.percentile(points[:, 2], 98))
    top = points[points[:, 2] >= top_z - 0.012]
    top = _highest_patch(top, top_z)
    xy = top[:, :2] - top[:, :2].mean(axis=0)
    if len(top) >= 3:
        _, vectors = np.linalg.eigh(np.cov(xy.T))
        minor = vectors[:, 0]
    else:
        minor = np.array([1.0, 0.0])
    # The jaws close along the tool's x axis (the sim's gripper, like the 2F-85): point it across the short side.
    yaw = math.atan2(float(minor[1]), float(minor[0]))
    yaw = (yaw + math.pi / 2) % math.pi - math.pi / 2
    position = np.array([*top[:, :2].mean(axis=0), top_z])
    return TopSurfaceGrasp(position=position, yaw=yaw, points=len(top))


def choose_set_aside_spot(ctx: SkillContext, place: str, target: np.ndarray | None) -> np.ndarray:
    """Where a wrongly grasped item goes: ``nearby`` (a free spot near the target, seen in a fresh frame
    fused into the run's workspace map), else the named place; the set-aside area when nothing is free."""
    places = ctx.world.places()
    count = int(ctx.metrics.values.get("items_set_aside", 0))
    if place == "nearby" and target is not None:
        from rfgrasp_bt.perception.workspace_map import WorkspaceMap

        workspace_map = ctx.resource("workspace_map", WorkspaceMap)
        workspace_map.integrate(ctx.camera.capture())
        spot = free_spot_near(workspace_map.heightmaps(), target, places, ctx.robot.tool_pose()[:2, 3])
        if spot is not None:
            return spot
        place = "set_aside"
    return set_aside_spot(places, place, target, count)


@register_skill
class MoveHome(Skill):
    """Move the tool to a home pose above the table (top-down), from where the camera overlooks the workspace."""

    NAME = "move_home"
    PORTS = {
        "position": InputPort(list[float], [0.05, 0.0, 0.45], doc="tool position [x, y, z] in the world frame (m)"),
        "yaw": InputPort(float, 0.0, doc="jaw yaw about the vertical (rad)"),
    }

    def initialise(self) -> None:
        x, y, z = (float(v) for v in self.get("position"))
        steps: list[Step] = [ToolMove((x, y, z), float(self.get("yaw")), label="home")]
        if self.ctx.robot.tool_pose()[2, 3] < CARRY_HEIGHT - 0.02:
            steps = lift_steps(self.ctx.robot) + steps
        self._script = MotionScript(self.ctx.robot, steps)

    def update(self) -> Status:
        status = self._script.advance()
        self.feedback_message = self._script.error or f"moving home: {self._script.current}"
        return status


@register_skill
class SetAside(Skill):
    """Put the held item down clear of the work: in the ``set_aside`` place, or ``nearby`` on free table.

    For a wrongly grasped item (a cover, a distractor). ``nearby`` picks a spot seen empty, at least
    16 cm from the target, closest to the tool (less travel); without one, or without a set-aside
    place, the item goes to the table margin farthest from the target. Items set aside are spread out.
    SUCCESS once released and the arm is back at carry height; FAILURE when nothing is held, or when
    the item slips out of the jaws before the release.
    """

    NAME = "set_aside"
    PORTS = {
        "place": InputPort(str, "set_aside", doc="a place from world.places(), or 'nearby' (free table)"),
        "away_from": InputPort(TagEstimate | None, None, doc="the target's estimate: the item goes down away from it"),
        "release_height": InputPort(float, 0.12, doc="tool height above the place when the jaws open (m)"),
    }

    def initialise(self) -> None:
        robot = self.ctx.robot
        self._script: MotionScript | None = None
        if robot.gripper_opening() < HOLDING_THRESHOLD:
            return
        away = self.get("away_from") if self.has("away_from") else None
        spot = choose_set_aside_spot(self.ctx, str(self.get("place")), away.position if away is not None else None)
        height = float(spot[2]) + float(self.get("release_height"))
        self._script = MotionScript(
            robot,
            release_steps(robot, spot, height, _settle_ticks(self.ctx.world.control_period)),
            holding_until="release",
        )

    def update(self) -> Status:
        if self._script is None:
            self.feedback_message = "nothing is held (the jaws are closed)"
            return Status.FAILURE
        status = self._script.advance()
        self.feedback_message = self._script.error or f"setting aside: {self._script.current}"
        if status == Status.SUCCESS:
            self.ctx.metrics.add("items_set_aside")
        return status


@register_skill
class PlaceInBin(Skill):
    """Carry the held item to a named bin and release it; SUCCESS only when the tag's RF estimate reads inside.

    The check after the release is the reader's, not the robot's belief: a fused RF estimate of
    ``tag`` must lie inside the place's box (within ``margin``). FAILURE at once when the jaws lose
    the item on the way (they close on nothing), so a tree can retrieve it again.
    """

    NAME = "place_in_bin"
    PORTS = {
        "tag": InputPort(str, doc="EPC of the held item's tag"),
        "place": InputPort(str, "bin", doc="name of a place from world.places()"),
        "release_height": InputPort(float, 0.14, doc="tool height above the bin's rim when the jaws open (m)"),
        "reads": InputPort(int, 5, doc="RF reads fused for the final check"),
        "margin": InputPort(float, 0.02, doc="tolerance around the bin's box for RF noise (m)"),
    }

    def initialise(self) -> None:
        self._script: MotionScript | None = None
        self._readings: TagReadings | None = None
        self._error = ""
        places = self.ctx.world.places()
        name = str(self.get("place"))
        if name not in places:
            self._error = f"no place '{name}'; the work cell has: {', '.join(sorted(places)) or 'none'}"
            return
        robot = self.ctx.robot
        if robot.gripper_opening() < HOLDING_THRESHOLD:
            self._error = "nothing is held (the jaws are closed)"
            return
        self._place = places[name]
        height = float(self._place.center[2]) + float(self.get("release_height"))
        spot = _spread(self._place, int(self.ctx.metrics.values.get("items_placed", 0)))
        steps = release_steps(robot, spot, height, _settle_ticks(self.ctx.world.control_period))
        self._script = MotionScript(robot, steps, holding_until="release")

    def update(self) -> Status:
        if self._script is None:
            self.feedback_message = self._error
            return Status.FAILURE
        if self._readings is None:
            status = self._script.advance()
            if status != Status.SUCCESS:
                self.feedback_message = self._script.error or f"placing in '{self._place.name}': {self._script.current}"
                return status
            reads = int(self.get("reads"))
            self._readings = TagReadings(str(self.get("tag")), reads, 3 * reads)
        self._readings.read(self.ctx.rfid)
        if not self._readings.complete:
            self.feedback_message = "reading the tag in the bin"
            return Status.RUNNING
        fused = self._readings.fused()
        if fused is None:
            self.feedback_message = self._readings.describe_miss()
            return Status.FAILURE
        p = fused.position
        where = f"'{fused.epc}' reads at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f})"
        if self._place.contains(p, float(self.get("margin"))):
            self.ctx.metrics.add("items_placed")
            self.feedback_message = f"{where}: inside '{self._place.name}'"
            return Status.SUCCESS
        self.feedback_message = f"{where}: outside '{self._place.name}' at {np.round(self._place.center, 2).tolist()}"
        return Status.FAILURE


@register_skill
class RemoveCover(Skill):
    """Take whatever lies on top of the target region (a cover, an item of the pile) off and set it aside.

    Looks down at the target's estimate, grasps the highest surface within ``radius`` of it
    top-down (jaws pre-shaped narrow, closing across that surface's short side: a cover's fold ridge),
    lifts, and asks the RF reader whether the target came up too. If the target tag follows the
    gripper, what was grasped is the target itself, not a cover: FAILURE, still holding it, so a tree
    can fall back to ``tag_in_gripper``. Otherwise the item goes to the set-aside place and the skill
    succeeds. FAILURE too when the jaws close on nothing. Counts a grasp attempt.
    """

    NAME = "remove_cover"
    PORTS = {
        "target": InputPort(TagEstimate, doc="the target tag's estimate (from locate_rfid)"),
        "radius": InputPort(float, 0.08, doc="search radius around the target for the top surface (m)"),
        "grip_depth": InputPort(float, 0.012, doc="how far below the top surface the fingertips close (m)"),
        "pre_opening": InputPort(float, 0.045, doc="jaw opening on the way down: narrow, to pass a sloping cover"),
        "place": InputPort(str, "set_aside", doc="where the cover goes: a place name, or 'nearby' (free table)"),
        "view_height": InputPort(float, 0.42, doc="tool height for the look-down view (m)"),
    }

    def initialise(self) -> None:
        target: TagEstimate = self.get("target")
        self._target = target
        x, y = float(target.position[0]), float(target.position[1])
        self._phase = "look down"
        self._script = MotionScript(
            self.ctx.robot,
            [*lift_steps(self.ctx.robot), ToolMove((x, y, float(self.get("view_height"))), label="look down")],
        )
        self._readings: TagReadings | None = None

    def update(self) -> Status:
        if self._phase == "grasp":
            return self._advance_grasp()
        if self._phase == "check":
            return self._check_target()
        status = self._script.advance()
        if status == Status.FAILURE:
            self.feedback_message = f"{self._phase}: {self._script.error}"
        elif status == Status.RUNNING:
            self.feedback_message = f"{self._phase}: {self._script.current}"
        elif self._phase == "look down":
            return self._plan_grasp()
        else:
            self.feedback_message = "cover removed and set aside"
            self.ctx.metrics.add("covers_removed")
        return status

    def _plan_grasp(self) -> Status:
        frame = self.ctx.camera.capture()
        grasp = find_top_surface_grasp(frame, self._target.position, float(self.get("radius")))
        if grasp is None:
            self.feedback_message = "nothing lies on top of the target region in the camera's view"
            return Status.FAILURE
        x, y, top = (float(v) for v in grasp.position)
        grip_z = max(top - float(self.get("grip_depth")), 0.01)
        ticks = _settle_ticks(self.ctx.world.control_period, 3.0)
        self._script = MotionScript(
            self.ctx.robot,
            [
                GripperMove(float(self.get("pre_opening")), label="pre-shape"),
                ToolMove((x, y, top + 0.10), grasp.yaw, label="approach"),
                ToolMove((x, y, grip_z), grasp.yaw, linear=True, label="descend", give_up_ticks=ticks),
                GripperMove(0.0, label="close", give_up_ticks=ticks),
                ToolMove((x, y, top + 0.15), grasp.yaw, linear=True, label="lift"),
            ],
        )
        self._phase = "grasp"
        self.feedback_message = (
            f"grasping the top surface at ({x:.2f}, {y:.2f}, {top:.2f}) seen in {grasp.points} points"
        )
        return Status.RUNNING

    def _advance_grasp(self) -> Status:
        status = self._script.advance()
        if status == Status.RUNNING:
            self.feedback_message = f"grasp: {self._script.current}"
            return status
        if status == Status.FAILURE:
            self.feedback_message = f"grasp: {self._script.error}"
            return status
        self.ctx.metrics.add("grasp_attempts")
        if self.ctx.robot.gripper_opening() < HOLDING_THRESHOLD:
            self.feedback_message = "the jaws closed on nothing: the top surface slipped or was missed"
            return Status.FAILURE
        self.ctx.metrics.add("grasp_successes")
        self._phase = "check"
        self._readings = TagReadings(self._target.epc, 5, 15)
        return Status.RUNNING

    def _check_target(self) -> Status:
        assert self._readings is not None
        self._readings.read(self.ctx.rfid)
        if not self._readings.complete:
            self.feedback_message = "checking whether the target came up"
            return Status.RUNNING
        fused = self._readings.fused()
        robot = self.ctx.robot
        if fused is not None and tag_follows_tool(fused, robot.tool_pose()[:3, 3], reach=0.12, min_lift=0.08):
            self.feedback_message = f"the grasped item is the target '{fused.epc}' itself, not a cover"
            return Status.FAILURE
        spot = choose_set_aside_spot(self.ctx, str(self.get("place")), self._target.position)
        settle = _settle_ticks(self.ctx.world.control_period)
        steps = release_steps(robot, spot, float(spot[2]) + 0.12, settle)
        self._script = MotionScript(robot, steps, holding_until="release")
        self._phase = "set aside"
        self.ctx.metrics.add("items_set_aside")
        return Status.RUNNING

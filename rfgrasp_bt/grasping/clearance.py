"""What a grasp must clear beyond the network's crop: the palm, the open fingers, the way across.

The network decides on an 11 cm crop around the attention centre; the gripper is larger than what it
sees there (the palm spans 11 cm along the closing axis, the open fingers stand 4.75 cm either side of
the grasp point) and the tool crosses the table to get there. These checks read the fused height map,
so the skill at run time and the training environment judge a grasp the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..interfaces import Robot
from ..kinematics import CAMERA_BODY_SIZE, GRIPPER, UR5E, ArmModel, GripperGeometry, arm_spheres, tips_below_tool
from ..motion.grasp import APPROACH_HEIGHT, camera_body_ends, wrist_points
from ..motion.links import link_clearances, way_clear
from ..motion.poses import tool_yaw, top_down_pose
from ..motion.wrist import wrist_turn

if TYPE_CHECKING:  # scipy is imported when a map is built, not when this module loads
    from ..perception.heightmap import HeightMaps
    from .policy import GraspDecision

__all__ = [
    "TRANSIT_CLEARANCE",
    "TRANSIT_HALF_WIDTH",
    "PALM_CLEARANCE",
    "FINGER_TOLERANCE",
    "palm_clears",
    "camera_clears",
    "camera_clearance",
    "fingers_clear",
    "fingers_off_fixtures",
    "pushed_grasp_clear",
    "fixture_tops",
    "jaws_span",
    "closes_on_item",
    "top_patch_extent",
    "TopPatches",
    "transit_height",
    "arm_transit_height",
    "links_clear",
    "arm_reaches",
    "feasibility",
    "clear_half_turns",
]

#: The tool moves across to a grasp this high (m) over what the map shows within
#: ``TRANSIT_HALF_WIDTH`` of its way (the open jaws and the wrist camera beside them).
TRANSIT_CLEARANCE = 0.06
TRANSIT_HALF_WIDTH = 0.08
#: The way across rises in steps of ``ARM_RAISE_STEP`` up to ``ARM_TRANSIT_CEILING`` (tool height, m) until the
#: arm's links (the upper arm, forearm and wrist, which the transit height does not look at) keep
#: :data:`~rfgrasp_bt.motion.links.ARM_CLEARANCE` from what the map shows.
ARM_RAISE_STEP = 0.05
ARM_TRANSIT_CEILING = 0.55
#: The collision spheres (names' prefixes) checked at the grasp pose (:func:`links_clear`).
_GRASP_LINKS = ("upper_arm", "forearm")
#: The wrist's spheres, which a grasp beside a tall box may only graze (see :func:`links_clear`).
_WRIST_LINKS = ("wrist1", "wrist2")
#: The palm must stay this far (m) above what the map shows under it at the grasp.
PALM_CLEARANCE = 0.01
#: The wrist camera's housing, as a sphere (m) about its optical centre (the planner's camera sphere).
CAMERA_RADIUS = 0.03
#: An open finger may come down on something at most this much (m) higher than the top it grasps:
#: loose clutter that the finger pushes aside, not a box wall or a divider.
FINGER_TOLERANCE = 0.01
#: Room (m) an open finger keeps from anything taller beside it: a finger 2 mm from a box's face scrapes
#: down it and stalls (stress soft_cover seed 98).
FINGER_CLEARANCE = 0.008
#: Map heights (m) below this are the table itself.
TABLE_LEVEL = 0.008
#: What a grasp closes on is the highest cell this close (m, xy) to its point.
GRASPED_TOP_RADIUS = 0.01
#: A top higher than this (m above the table) whose surroundings (the seen cells SUPPORT_RING, m, around it) stand
#: by their median more than WALL_DROP (m) lower is a wall's edge, no item: the cell's items are 3.5-7 cm tall,
#: its dividers and boxes 18-24 cm. A cell with taller items standing alone raises MAX_ITEM_TOP.
MAX_ITEM_TOP = 0.15
WALL_DROP = 0.10
SUPPORT_RING = (0.03, 0.06)
#: Height band (m) of a cell's top patch: the cells about as high as it that join it.
PATCH_BAND = 0.005
#: A top patch reaching farther than this (m) along some direction is a fixture's (an open box's rim, a divider's
#: ridge, a box's top), no loose item: the cell's items are 3.5-7 cm across.
FIXTURE_EXTENT = 0.12
#: An open finger's tips stay this far (m) above a fixture's top under them: a rim read level with the tips is one
#: the finger lands on (stress multi_pile 743: a rim 1 mm over the tips, 18 contacts in one grasp).
FIXTURE_GAP = 0.005
#: Directions (rad) along which a patch's reach is measured for :data:`FIXTURE_EXTENT`.
_FIXTURE_YAWS = (0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4)


def palm_clears(heightmaps: HeightMaps, position: np.ndarray, yaw: float, gripper: GripperGeometry = GRIPPER) -> bool:
    """Whether the palm, over a top-down grasp at ``position`` with the jaws closing along ``yaw``, clears the map.

    The palm (11 cm along the closing axis) reaches past the 11 cm RF crop the network decides on, so
    a grasp beside a tall box can look good to the network and still drive the palm into the box.
    """
    bottom = float(position[2]) + float(UR5E.flange_to_tool[2, 3]) - gripper.palm_size[2]
    along = np.array([math.cos(yaw), math.sin(yaw)]) * (gripper.palm_size[0] / 2 + PALM_CLEARANCE)
    center = np.asarray(position, dtype=float)[:2]
    top = heightmaps.highest_along(center - along, center + along, gripper.palm_size[1] / 2 + PALM_CLEARANCE)
    return top < bottom - PALM_CLEARANCE


def fingers_clear(heightmaps: HeightMaps, position: np.ndarray, yaw: float, gripper: GripperGeometry = GRIPPER) -> bool:
    """Whether both open fingers come down beside what the grasp closes on, not onto something taller.

    A grasp on an item against a box wall or a divider closes across it: one finger lands on the wall
    (the palm, higher up, may still clear a low box). The top the grasp closes on is the highest cell
    within 1 cm of ``position``; each finger's footprint (its thickness along the closing axis, its
    width across, plus :data:`FINGER_CLEARANCE` all round) may rise at most :data:`FINGER_TOLERANCE`
    above it. A finger on a top as high as the grasped one passes (loose clutter slides aside):
    :func:`jaws_span` rejects the grasp whose "item" is the top of a box reaching past the jaws.
    """
    center = np.asarray(position, dtype=float)[:2]
    cell = heightmaps.resolution
    grasped_top = heightmaps.highest_along(center, center, GRASPED_TOP_RADIUS)
    closing = np.array([math.cos(yaw), math.sin(yaw)])
    offset = gripper.stroke / 2 + gripper.finger_size[0] / 2
    margin = max(cell, FINGER_CLEARANCE)
    half_thickness = gripper.finger_size[0] / 2 + margin
    for side in (1.0, -1.0):
        finger = center + side * offset * closing
        top = heightmaps.highest_along(
            finger - half_thickness * closing,
            finger + half_thickness * closing,
            gripper.finger_size[1] / 2 + margin,
        )
        if top > grasped_top + FINGER_TOLERANCE:
            return False
    return True


def fingers_off_fixtures(
    heightmaps: HeightMaps,
    position: np.ndarray,
    yaw: float,
    gripper: GripperGeometry = GRIPPER,
    fixtures: Callable[[np.ndarray], np.ndarray] | None = None,
    arm: ArmModel = UR5E,
) -> bool:
    """Whether neither open finger comes down through a fixture's top on its way to the grasp.

    :func:`fingers_clear` lets a finger land on a top as high as the one grasped, since loose clutter slides
    aside; an open box's rim does not (stress multi_pile seeds 483, 492, 498: a heap item grasped 8.6 cm up,
    the fingertips to 7.6 cm, one finger on the 10 cm rim of the box the heap lies in). No cell under a finger's
    footprint (as :func:`fingers_clear` draws it) higher than :data:`FIXTURE_GAP` below the fingertips, and above the
    table, may be a fixture's (:func:`fixture_tops`). Pass the seen map (:meth:`WorkspaceMap.heightmaps`): the
    cautious map's 1 cm steps join patches. ``fixtures``: :func:`fixture_tops` of the map, to share its work over
    many checks.
    """
    center = np.asarray(position, dtype=float)[:2]
    tips = float(position[2]) - tips_below_tool(gripper, arm)
    is_fixture = fixtures or fixture_tops(heightmaps)
    closing = np.array([math.cos(yaw), math.sin(yaw)])
    across = np.array([-closing[1], closing[0]])
    offset = gripper.stroke / 2 + gripper.finger_size[0] / 2
    margin = max(heightmaps.resolution, FINGER_CLEARANCE)
    half_along, half_across = gripper.finger_size[0] / 2 + margin, gripper.finger_size[1] / 2 + margin
    step = heightmaps.resolution / 2
    along_steps = np.arange(-half_along, half_along + 1e-9, step)
    across_steps = np.arange(-half_across, half_across + 1e-9, step)
    for side in (1.0, -1.0):
        finger = center + side * offset * closing
        points = finger + along_steps[:, None, None] * closing + across_steps[None, :, None] * across
        cells = heightmaps.world_to_pixel(points.reshape(-1, 2))  # a cell read twice is judged alike
        cells = cells[heightmaps.contains(cells)]
        heights = heightmaps.height[cells[:, 0], cells[:, 1]]
        pushed = cells[(heights > max(tips - FIXTURE_GAP, TABLE_LEVEL)) & heightmaps.observed[cells[:, 0], cells[:, 1]]]
        if len(pushed) and bool(np.any(is_fixture(pushed))):
            return False
    return True


def pushed_grasp_clear(heightmaps: HeightMaps, seen: HeightMaps | None = None) -> Callable[[np.ndarray, float], bool]:
    """The grasp primitive's check of a descent pushed aside (``GraspPrimitive(pushed_clear=...)``): whether, at the
    grasp's height where the push takes it, the palm clears the map and no open finger comes down through a fixture's
    top on ``seen`` (the plain map), as :func:`feasibility` asks of a grasp. A divider or a box wall beside the grasp
    does not give way (stress single_target 761, 769, multi_pile 776: pushed 12-21 mm, the palm or the other finger
    into the wall); loose clutter under a finger slides aside, and a finger over an item taller than the one grasped
    (which :func:`fingers_clear` refuses at the aim) pushes it too (multi_pile 781, 814: grasps that lifted)."""
    plain = heightmaps if seen is None else seen
    fixtures = fixture_tops(plain)

    def clear(position: np.ndarray, yaw: float) -> bool:
        return palm_clears(heightmaps, position, yaw) and fingers_off_fixtures(plain, position, yaw, fixtures=fixtures)

    return clear


class TopPatches:
    """A height map's top patches: per height band of :data:`PATCH_BAND`, the seen cells about as high joined into
    patches, labelled once per band, each patch's points found once; what :func:`top_patch_extent` and
    :func:`fixture_tops` both measure, so one instance serves both over a decision's candidates."""

    def __init__(self, heightmaps: HeightMaps) -> None:
        self.heightmaps = heightmaps
        self._labels: dict[int, np.ndarray] = {}
        self._points: dict[tuple[int, int], np.ndarray] = {}

    @staticmethod
    def level(height: float) -> int:
        """The band a height lies in."""
        return int(round(float(height) / PATCH_BAND))

    def labels(self, level: int) -> np.ndarray:
        """Patch labels (H, W) of the band ``level``: 0 outside it."""
        if level not in self._labels:
            from scipy import ndimage

            maps = self.heightmaps
            band = np.abs(maps.height - level * PATCH_BAND) <= PATCH_BAND
            self._labels[level] = ndimage.label(maps.observed & band)[0]
        return self._labels[level]

    def points(self, level: int, label: int) -> np.ndarray:
        """The patch's cells (N, 2) in metres from the map's corner (rows follow x, columns y)."""
        if (level, label) not in self._points:
            self._points[level, label] = np.argwhere(self.labels(level) == label) * self.heightmaps.resolution
        return self._points[level, label]


def fixture_tops(heightmaps: HeightMaps, patches: TopPatches | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """Cells (N, 2) -> whether each lies on a fixture's top: its top patch (:class:`TopPatches`, as
    :func:`top_patch_extent` measures it) reaches farther than :data:`FIXTURE_EXTENT` along one of four
    directions. Judged once per patch."""
    patches = patches or TopPatches(heightmaps)
    verdicts: dict[tuple[int, int], bool] = {}
    directions = np.array([[math.cos(a), math.sin(a)] for a in _FIXTURE_YAWS]).T

    def verdict(level: int, label: int) -> bool:
        if (level, label) not in verdicts:
            reach = np.ptp(patches.points(level, label) @ directions, axis=0)
            verdicts[level, label] = bool(np.max(reach) + heightmaps.resolution > FIXTURE_EXTENT)
        return verdicts[level, label]

    def on_fixture(cells: np.ndarray) -> np.ndarray:
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        heights = heightmaps.height[cells[:, 0], cells[:, 1]].astype(np.float64)
        cell_levels = np.round(heights / PATCH_BAND).astype(np.int64)  # TopPatches.level, for many cells
        out = np.zeros(len(cells), dtype=bool)
        for level in (int(v) for v in np.unique(cell_levels)):
            at = cell_levels == level
            cell_labels = patches.labels(level)[cells[at, 0], cells[at, 1]]
            out[at] = [verdict(level, int(label)) for label in cell_labels]
        return out

    return on_fixture


def top_patch_extent(heightmaps: HeightMaps, patches: TopPatches | None = None) -> Callable[[int, int, float], float]:
    """How far (m) the patch of cells about as high as a cell, and joined to it, reaches along a jaw yaw.

    What the jaws close on must fit between them as a whole: the corner of a tall box is narrow where the
    fingers come down, but its flat top reaches on past them; a fold reaches far only along itself.
    """
    patches = patches or TopPatches(heightmaps)

    def extent(row: int, col: int, yaw: float) -> float:
        level = TopPatches.level(heightmaps.height[row, col])
        label = int(patches.labels(level)[row, col])
        along = patches.points(level, label) @ np.array([math.cos(yaw), math.sin(yaw)])
        return float(np.ptp(along)) + heightmaps.resolution

    return extent


def jaws_span(
    heightmaps: HeightMaps,
    position: np.ndarray,
    yaw: float,
    gripper: GripperGeometry = GRIPPER,
    extent: Callable[[int, int, float], float] | None = None,
) -> bool:
    """Whether what a grasp at ``position`` closes on fits between the open jaws along ``yaw`` as a whole.

    Beside a tall box the network's best pixel can be the box's edge: the fingers clear it (the far one comes
    down beside the box, the near one on its top, no higher than what it grasps), but the jaws span 8.5 cm
    and the box top reaches on for 12. ``extent``: :func:`top_patch_extent` of the map, to share its work
    over many checks.
    """
    center = heightmaps.world_to_pixel(np.asarray(position, dtype=float)[:2])
    n = int(math.ceil(GRASPED_TOP_RADIUS / heightmaps.resolution))
    low, high = np.maximum(center - n, 0), np.minimum(center + n + 1, heightmaps.shape)
    if np.any(low >= high):
        return True
    window = heightmaps.height[low[0] : high[0], low[1] : high[1]]
    top = low + np.array(np.unravel_index(int(np.argmax(window)), window.shape))  # the top the grasp closes on
    if heightmaps.height[top[0], top[1]] < TABLE_LEVEL:
        return True  # bare table: nothing there to strike (and a miss there tells the RF estimate is off)
    reach = (extent or top_patch_extent(heightmaps))(int(top[0]), int(top[1]), yaw)
    return reach <= gripper.stroke


def closes_on_item(heightmaps: HeightMaps, position: np.ndarray) -> bool:
    """Whether what a grasp at ``position`` closes on can be an item, not the top edge of a wall.

    A divider's top is a 2 cm ridge: it fits between the jaws, both fingers come down beside it (or one on the
    ridge itself, closing aslant), and the network (which sees an 11 cm crop of it) can rate it best; the jaws
    then clamp a wall the arm cannot lift (stress single_target seed 197: eight grasps on one divider, each a
    contact). A top higher than :data:`MAX_ITEM_TOP` is an item only where it stands on others: where the seen
    cells :data:`SUPPORT_RING` (m) around it stand, by their median, at most :data:`WALL_DROP` lower (stress
    multi_pile seed 230: five items heaped in an open box, the top one 15 cm up). Around a wall's edge most of
    them are the floor either side of it.
    """
    center = np.asarray(position, dtype=float)[:2]
    top = heightmaps.highest_along(center, center, GRASPED_TOP_RADIUS)
    if top <= MAX_ITEM_TOP:
        return True
    inner, outer = SUPPORT_RING
    low = np.maximum(heightmaps.world_to_pixel(center - outer), 0)
    high = np.minimum(heightmaps.world_to_pixel(center + outer) + 1, heightmaps.shape)
    window = (slice(int(low[0]), int(high[0])), slice(int(low[1]), int(high[1])))
    rows, cols = np.indices(heightmaps.height[window].shape)
    xy = heightmaps.pixel_to_world(np.stack([rows + low[0], cols + low[1]], axis=-1))
    distance = np.linalg.norm(xy - center, axis=-1)
    ring = (distance >= inner) & (distance <= outer) & heightmaps.observed[window]
    return bool(ring.any()) and float(np.median(heightmaps.height[window][ring])) >= top - WALL_DROP


def transit_height(heightmaps: HeightMaps, tool_xy: np.ndarray, position: np.ndarray) -> float:
    """World z the tool keeps crossing from ``tool_xy`` to above ``position``: clear of the map on the way.

    Given :meth:`WorkspaceMap.cautious_heightmaps`, also clear of what may stand there unseen (a wall
    whose top no frame saw).
    """
    return heightmaps.highest_along(tool_xy, position, TRANSIT_HALF_WIDTH) + TRANSIT_CLEARANCE


def arm_transit_height(
    robot: Robot,
    obstacle_distance: Callable[[np.ndarray], np.ndarray],
    position: np.ndarray,
    yaw: float,
    height: float,
    arm: ArmModel = UR5E,
) -> float:
    """The lowest tool height from ``height`` up at which the arm's links clear the map on the way to a grasp.

    The way is the grasp primitive's: straight up from where the tool is, then level to above ``position``.
    :func:`transit_height` clears the tool's way only; reaching out over a tall divider the forearm runs
    lower than the tool and struck it (stress multi_pile seed 142: ten approaches stopped against the same
    divider). Each height is checked by :func:`~rfgrasp_bt.motion.links.way_clear`.
    ``height`` itself when no height up to :data:`ARM_TRANSIT_CEILING` clears.
    """
    start = robot.tool_pose()
    goal = top_down_pose(np.asarray(position, dtype=float), yaw)

    def clear_at(level: float) -> bool:
        top = start.copy()
        top[2, 3] = max(float(start[2, 3]), level)
        above = goal.copy()
        above[2, 3] = level
        return way_clear(robot, obstacle_distance, [top, above], arm)

    level = height
    while level <= ARM_TRANSIT_CEILING + 1e-9:
        if clear_at(level):
            return level
        level += ARM_RAISE_STEP
    return height


def camera_clears(heightmaps: HeightMaps, position: np.ndarray, yaw: float, arm: ArmModel = UR5E) -> bool:
    """Whether the wrist camera and its mount, beside the gripper of a top-down grasp at ``position``, ``yaw``,
    stay above what the map shows under them: the camera comes down with the gripper, and beside a tall
    box it strikes the box before the fingers reach the grasp. The housing's length too: what stands under it from
    end to end (:func:`~rfgrasp_bt.motion.grasp.camera_body_ends`), with :data:`PALM_CLEARANCE` all round, must lie
    a housing's depth below its lowest end."""
    for point in wrist_points(position, yaw, arm):
        top = heightmaps.highest_along(point[:2], point[:2], CAMERA_RADIUS)
        if float(point[2]) - CAMERA_RADIUS < top + PALM_CLEARANCE:
            return False
    ends = camera_body_ends(position, yaw, arm)
    along = (ends[0, :2] - ends[1, :2]) / np.linalg.norm(ends[0, :2] - ends[1, :2])
    top = heightmaps.highest_along(
        ends[0, :2] + PALM_CLEARANCE * along,
        ends[1, :2] - PALM_CLEARANCE * along,
        CAMERA_BODY_SIZE[1] / 2 + PALM_CLEARANCE,
    )
    return float(ends[:, 2].min()) - CAMERA_BODY_SIZE[2] >= top + PALM_CLEARANCE


def camera_clearance(heightmaps: HeightMaps) -> Callable[[np.ndarray], np.ndarray]:
    """Heights (m) of world points (N, 3) above what the map shows under them, less the camera's radius: the
    ``clearance`` the grasp primitive turns the wrist by where there is a height map but no TSDF (the cover
    grasp's look-down frame)."""

    def clearance(points: np.ndarray) -> np.ndarray:
        tops = [heightmaps.highest_along(p[:2], p[:2], CAMERA_RADIUS) for p in np.asarray(points)]
        return np.asarray(points)[:, 2] - CAMERA_RADIUS - np.array(tops)

    return clearance


def links_clear(
    obstacle_distance: Callable[[np.ndarray], np.ndarray],
    arm: ArmModel = UR5E,
    wrist: bool = False,
    heightmaps: HeightMaps | None = None,
) -> Callable[[np.ndarray], bool]:
    """Whether the upper arm and forearm at joints ``q`` stay out of the map (their collision spheres touch no
    mapped voxel): at a grasp beyond a tall divider the upper arm comes down on it before the fingers reach the
    grasp (stress multi_pile seed 142). With ``wrist``, the first two wrist links too: beside a box as tall as
    the wrist above the grasp, the wrist hangs over its top edge and grazes it (paper M1N1/27, M5N15/24). No
    margin: the spheres already bound the links, and the wrist passes within millimetres of a box it clears.

    With ``heightmaps`` (:meth:`WorkspaceMap.wall_heightmaps`), the wrist's spheres must clear it too: a box top
    that no frame saw has no voxels, and the wrist came down on it (stress single_target 1186, sorting 1184: 4-10 cm
    from the nearest voxel, on the top's edge)."""
    clearances = link_clearances(obstacle_distance, _GRASP_LINKS + (_WRIST_LINKS if wrist else ()), arm)
    if not wrist or heightmaps is None:
        return lambda q: bool(np.all(clearances(q) >= 0.0))
    reach = max(s.radius for s in arm_spheres(arm) if s.name.startswith(_WRIST_LINKS))  # farther: no contact
    on_map = link_clearances(lambda points: heightmaps.surface_distance(points, reach), _WRIST_LINKS, arm)
    return lambda q: bool(np.all(clearances(q) >= 0.0) and np.all(on_map(q) >= 0.0))


def arm_reaches(
    robot: Robot,
    obstacle_distance: Callable[[np.ndarray], np.ndarray] | None = None,
    wrist: bool = False,
    seed: np.ndarray | None = None,
    other_wrist: bool = False,
    heightmaps: HeightMaps | None = None,
) -> Callable[[np.ndarray], bool]:
    """Whether the arm reaches a tool pose (IK from ``seed``, else from where it stands) with its upper arm and
    forearm (and, with ``wrist``, its wrist) out of ``obstacle_distance``'s obstacles (:func:`links_clear`).
    With ``other_wrist``, also where the nearest configuration's links meet the map but the other wrist
    configuration's clear it, turned into above the grasp (:func:`~rfgrasp_bt.motion.wrist.wrist_turn`, from
    the grasp primitive's lowest approach): the primitive then grasps so.

    With ``wrist`` and ``heightmaps``, the wrist's spheres clear the height map too (:func:`links_clear`).

    Pass ``seed`` to call it off the control thread: IK from an explicit seed reads no robot state."""
    arm_clear = (
        None if obstacle_distance is None else links_clear(obstacle_distance, wrist=wrist, heightmaps=heightmaps)
    )

    def reaches(pose: np.ndarray) -> bool:
        q = robot.solve_ik(pose, seed)
        if q is None:
            return False
        if arm_clear is None or arm_clear(q):
            return True
        if not other_wrist or obstacle_distance is None:
            return False
        turn = wrist_turn(robot, obstacle_distance, pose[:3, 3], tool_yaw(pose), APPROACH_HEIGHT, seed, near=q)
        return turn is not None

    return reaches


def feasibility(
    heightmaps: HeightMaps,
    robot: Robot,
    obstacle_distance: Callable[[np.ndarray], np.ndarray] | None = None,
    wrist: bool = False,
    seen: HeightMaps | None = None,
    wrist_heightmaps: HeightMaps | None = None,
) -> Callable[[GraspDecision], bool]:
    """The check :meth:`GraspPolicy.decide` applies to its candidates: palm and fingers clear (no finger through
    a fixture's top on the seen map), what the jaws close on fits between them and is no fixture's edge, and at
    one of the two half turns the wrist camera clears the map and the arm reaches (IK) with its upper arm and
    forearm (and, with ``wrist``, its wrist) out of ``obstacle_distance``'s obstacles, in the other wrist
    configuration where the nearest one's meet them (:func:`arm_reaches`; the map's, where there is one).

    Pass :meth:`WorkspaceMap.cautious_heightmaps` where there is a map: what a frame never saw counts. Then pass
    the plain :meth:`WorkspaceMap.heightmaps` as ``seen``: what the jaws close on must be an item on both. The
    cautious map raises cells to voxel boundaries, 1 cm steps that break a box's top into patches the jaws span
    (stress single_target seed 471: the jaws closed on the corner of an 18.5 cm box the seen map called a 1 m top).
    With ``wrist``, pass :meth:`WorkspaceMap.wall_heightmaps` as ``wrist_heightmaps``: the wrist's spheres must clear
    it too (:func:`links_clear`).
    """

    maps = [heightmaps] if seen is None or seen is heightmaps else [heightmaps, seen]
    patches = [TopPatches(m) for m in maps]
    extents = [top_patch_extent(m, p) for m, p in zip(maps, patches, strict=True)]
    fixtures = fixture_tops(maps[-1], patches[-1])
    reaches = arm_reaches(robot, obstacle_distance, wrist=wrist, other_wrist=True, heightmaps=wrist_heightmaps)

    def an_item(decision: GraspDecision) -> bool:
        return all(
            jaws_span(m, decision.position, decision.yaw, extent=extent) and closes_on_item(m, decision.position)
            for m, extent in zip(maps, extents, strict=True)
        )

    def feasible(decision: GraspDecision) -> bool:
        if not palm_clears(heightmaps, decision.position, decision.yaw):
            return False
        if not fingers_clear(heightmaps, decision.position, decision.yaw):
            return False
        if not fingers_off_fixtures(maps[-1], decision.position, decision.yaw, fixtures=fixtures):
            return False
        if not an_item(decision):
            return False
        return bool(clear_half_turns(heightmaps, reaches, decision))

    return feasible


def clear_half_turns(
    heightmaps: HeightMaps, reaches: Callable[[np.ndarray], bool], decision: GraspDecision
) -> tuple[float, ...]:
    """The turns (0, pi) of a grasp's yaw at which the wrist camera clears the map and the arm ``reaches`` it
    (:func:`arm_reaches`): the half turns :func:`feasibility` accepts a grasp at, and the grasp primitive may take."""
    return tuple(
        turn
        for turn in (0.0, math.pi)
        if camera_clears(heightmaps, decision.position, decision.yaw + turn)
        and reaches(top_down_pose(decision.position, decision.yaw + turn))
    )

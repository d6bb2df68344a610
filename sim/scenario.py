"""Scenario files: parse and validate a YAML (or an already-built dict) into typed specs.

Every problem is collected with its ``path:line:col`` (positions come from
:mod:`rfgrasp_bt.yamlpos`; dicts built in code report ``1:1``) and raised together as one
:class:`~rfgrasp_bt.errors.InputError`. The schema, with defaults, is documented in
``sim/scenarios/README.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rfgrasp_bt import bundled
from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.errors import InputError, Problem
from rfgrasp_bt.inputcheck import Checker
from rfgrasp_bt.kinematics import UR5E
from rfgrasp_bt.yamlpos import load

from .rf import RFModel

__all__ = [
    "COLORS",
    "DISTRACTOR_COLORS",
    "ObjectSpec",
    "OccluderSpec",
    "CoverSpec",
    "PileSpec",
    "BinSpec",
    "AreaSpec",
    "CameraSpec",
    "ScenarioSpec",
    "parse_scenario",
    "load_scenario",
    "DEFAULT_START_JOINTS",
]

COLORS: dict[str, tuple[float, float, float]] = {
    "green": (0.10, 0.75, 0.15),
    "red": (0.85, 0.12, 0.10),
    "blue": (0.12, 0.25, 0.85),
    "yellow": (0.92, 0.82, 0.10),
    "orange": (0.95, 0.50, 0.08),
    "purple": (0.55, 0.20, 0.70),
    "pink": (0.95, 0.45, 0.65),
    "brown": (0.50, 0.32, 0.16),
    "grey": (0.55, 0.55, 0.55),
    "white": (0.92, 0.92, 0.90),
    "black": (0.08, 0.08, 0.08),
    "cardboard": (0.72, 0.56, 0.36),
    "beige": (0.85, 0.78, 0.62),
}
#: What distractors may be painted: never green (the colour baseline's cue is the target's green).
DISTRACTOR_COLORS = ("red", "blue", "yellow", "orange", "purple", "pink", "brown", "grey", "white")
SHAPES = ("box", "cylinder", "prism")
#: Wrist camera at (0.05, 0, 0.45) looking down and forward at (0.22, 0, 0) (image up = +x): tall occluders cast
#: shadows long enough to hide a block.
DEFAULT_START_JOINTS = (-0.9083, -2.6691, 2.4811, -1.6112, -1.2884, -0.8757)


@dataclass(frozen=True)
class ObjectSpec:
    """A movable block. ``size``: box (x, y, z); cylinder (diameter, height); prism (length, width, height)."""

    name: str
    shape: str
    size: tuple[float, ...]
    position: tuple[float, float, float | None]  # z None = resting on what is below
    yaw: float
    color: tuple[float, float, float]
    color_name: str
    mass: float
    epc: str | None = None
    attributes: dict[str, Any] = field(default_factory=dict)
    tag_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def extents(self) -> tuple[float, float, float]:
        """Full bounding-box extents (x, y, z) in the object's frame."""
        if self.shape == "cylinder":
            return (self.size[0], self.size[0], self.size[1])
        return (self.size[0], self.size[1], self.size[2])


@dataclass(frozen=True)
class OccluderSpec:
    """A static box or divider that hides the region behind it from the camera."""

    name: str
    kind: str
    size: tuple[float, float, float]
    position: tuple[float, float]
    yaw: float
    color: tuple[float, float, float]


@dataclass(frozen=True)
class CoverSpec:
    """A soft cover: a chain of thin hinged plates, each with a small fold ridge the gripper can pinch."""

    name: str
    size: tuple[float, float]
    position: tuple[float, float]
    yaw: float
    segments: int
    thickness: float
    color: tuple[float, float, float]


@dataclass(frozen=True)
class PileSpec:
    """Untagged distractors dropped around (and onto) a point or an object, seeded by the world's seed."""

    name: str
    center: tuple[float, float] | None
    around: str | None
    count: int
    radius: float
    shapes: tuple[str, ...]
    size_range: tuple[float, float]


@dataclass(frozen=True)
class BinSpec:
    """An open, static sorting bin. ``size``: outer (x, y, z)."""

    name: str
    size: tuple[float, float, float]
    position: tuple[float, float]
    wall: float
    color: tuple[float, float, float]


@dataclass(frozen=True)
class AreaSpec:
    name: str
    position: tuple[float, float]
    size: tuple[float, float]


@dataclass(frozen=True)
class CameraSpec:
    width: int = 320
    height: int = 240
    hfov_deg: float = 65.0
    depth_noise: float = 0.0  # m of standard deviation at 1 m, growing with depth^2


@dataclass(frozen=True)
class ScenarioSpec:
    name: str
    source: str
    description: str
    start_joints: tuple[float, ...]
    camera: CameraSpec
    rf: RFModel
    targets: tuple[str, ...]
    objects: tuple[ObjectSpec, ...]
    occluders: tuple[OccluderSpec, ...]
    covers: tuple[CoverSpec, ...]
    piles: tuple[PileSpec, ...]
    bins: tuple[BinSpec, ...]
    set_aside: AreaSpec


class _Checker(Checker):
    """Reads typed values out of located YAML, collecting every problem instead of stopping."""

    def mapping(self, parent: Any, key: Any, what: str, allowed: set[str]) -> dict | None:
        value = parent.get(key) if isinstance(parent, dict) else None
        if value is None:
            return {}
        if not isinstance(value, dict):
            self.error(parent, key, f"{what} must be a mapping, got {type(value).__name__}")
            return None
        self.unknown_keys(value, allowed, what)
        return value

    def number(
        self, m: dict, key: str, default: float | None, what: str, low: float = -math.inf, high: float = math.inf
    ) -> float | None:
        if key not in m:
            if default is None:
                self.error(m, key, f"{what}: missing required '{key}'")
            return default
        value = m[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.error(m, key, f"{what}.{key} must be a number, got {value!r}")
            return default
        if not low <= value <= high:
            self.error(m, key, f"{what}.{key} = {value} is outside [{low:g}, {high:g}]")
            return default
        return float(value)

    def integer(self, m: dict, key: str, default: int, what: str, low: int, high: int) -> int:
        value = m.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            self.error(m, key, f"{what}.{key} must be an integer in [{low}, {high}], got {value!r}")
            return default
        return value

    def vector(
        self,
        m: dict,
        key: str,
        lengths: tuple[int, ...],
        what: str,
        default: tuple[float, ...] | None = None,
        positive: bool = False,
    ) -> tuple[float, ...] | None:
        if key not in m:
            if default is None:
                self.error(m, key, f"{what}: missing required '{key}'")
            return default
        value = m[key]
        ok = isinstance(value, list) and len(value) in lengths
        ok = ok and all(not isinstance(v, bool) and isinstance(v, int | float) for v in value)
        if not ok:
            shape = " or ".join(str(n) for n in lengths)
            self.error(m, key, f"{what}.{key} must be a list of {shape} numbers, got {value!r}")
            return default
        if positive and any(v <= 0 for v in value):
            self.error(m, key, f"{what}.{key} must be positive, got {value!r}")
            return default
        return tuple(float(v) for v in value)

    def string(self, m: dict, key: str, default: str | None, what: str, choices: tuple[str, ...] = ()) -> str | None:
        if key not in m:
            if default is None:
                self.error(m, key, f"{what}: missing required '{key}'")
            return default
        value = m[key]
        if not isinstance(value, str) or not value:
            self.error(m, key, f"{what}.{key} must be a non-empty string, got {value!r}")
            return default
        if choices and value not in choices:
            self.unknown_choice(m, key, f"{what}.{key}", choices)
            return default
        return value

    def color(self, m: dict, key: str, default: str, what: str) -> tuple[tuple[float, float, float], str]:
        value = m.get(key, default)
        if isinstance(value, str):
            if value not in COLORS:
                self.unknown_choice(m, key, f"{what}.{key} colour", list(COLORS))
                return COLORS[default], default
            return COLORS[value], value
        rgb = self.vector(m, key, (3,), what, COLORS[default])
        assert rgb is not None
        if any(not 0 <= c <= 1 for c in rgb):
            self.error(m, key, f"{what}.{key} components must lie in [0, 1]")
            return COLORS[default], default
        return (rgb[0], rgb[1], rgb[2]), "custom"

    def items(self, doc: dict, key: str) -> list:
        value = doc.get(key)
        if value is None:
            return []
        if not isinstance(value, list):
            self.error(doc, key, f"'{key}' must be a list")
            return []
        good = []
        for i, item in enumerate(value):
            if isinstance(item, dict):
                good.append(item)
            else:
                self.error(value, i, f"{key}[{i}] must be a mapping, got {type(item).__name__}")
        return good


_TOP_KEYS = {
    "name",
    "description",
    "robot",
    "camera",
    "rf",
    "targets",
    "objects",
    "occluders",
    "covers",
    "piles",
    "bins",
    "set_aside",
    "generated",
}
_OBJECT_KEYS = {"name", "shape", "size", "position", "yaw_deg", "color", "mass", "tag"}
_TAG_KEYS = {"epc", "attributes", "offset"}
_OCCLUDER_KEYS = {"name", "kind", "size", "position", "yaw_deg", "color"}
_COVER_KEYS = {"name", "size", "position", "yaw_deg", "segments", "thickness", "color"}
_PILE_KEYS = {"name", "center", "around", "count", "radius", "shapes", "size_range"}
_BIN_KEYS = {"name", "size", "position", "wall", "color"}
_AREA_KEYS = {"position", "size"}
_RF_KEYS = {
    "antennas",
    "range_noise",
    "antenna_miss_rate",
    "read_miss_rate",
    "outlier_rate",
    "outlier_bias",
    "min_antennas",
}
_SIZE_LENGTHS = {"box": 3, "cylinder": 2, "prism": 3}


def _on_table(c: _Checker, m: dict, key: str, xy: tuple[float, ...] | None, what: str, margin: float = 0.0) -> None:
    if xy is None:
        return
    (x0, x1), (y0, y1) = WORKSPACE.x_range, WORKSPACE.y_range
    if not (x0 - margin <= xy[0] <= x1 + margin and y0 - margin <= xy[1] <= y1 + margin):
        c.error(m, key, f"{what}.{key} = [{xy[0]:g}, {xy[1]:g}] is off the table (x {x0:g}..{x1:g}, y {y0:g}..{y1:g})")


def _names(c: _Checker, items: list[dict], key: str, prefix: str, used: dict[str, str]) -> list[str]:
    names = []
    for i, item in enumerate(items):
        name = c.string(item, "name", f"{prefix}_{i}", f"{key}[{i}]") or f"{prefix}_{i}"
        if name in used:
            c.error(item, "name", f"{key}[{i}].name '{name}' is already used by {used[name]}")
        used[name] = f"{key}[{i}]"
        names.append(name)
    return names


def _objects(c: _Checker, doc: dict, used: dict[str, str], targets: set[str]) -> list[ObjectSpec]:
    out = []
    items = c.items(doc, "objects")
    names = _names(c, items, "objects", "object", used)
    epcs: dict[str, str] = {}
    for i, (m, name) in enumerate(zip(items, names, strict=True)):
        what = f"objects[{i}]"
        c.unknown_keys(m, _OBJECT_KEYS, what)
        shape = c.string(m, "shape", "box", what, SHAPES) or "box"
        size = c.vector(m, "size", (_SIZE_LENGTHS[shape],), what, positive=True)
        if size is not None and max(size) > 0.3:
            c.error(m, "size", f"{what}.size: a block larger than 0.3 m belongs under 'occluders'")
        pos = c.vector(m, "position", (2, 3), what)
        _on_table(c, m, "position", pos, what)
        tag = c.mapping(m, "tag", f"{what}.tag", _TAG_KEYS)
        epc = None
        attributes: dict[str, Any] = {}
        offset = (0.0, 0.0, 0.0)
        if tag:
            epc = c.string(tag, "epc", None, f"{what}.tag")
            if epc is not None and epc in epcs:
                c.error(tag, "epc", f"{what}.tag.epc '{epc}' is already used by {epcs[epc]}")
            if epc is not None:
                epcs[epc] = what
            raw = tag.get("attributes", {})
            if not isinstance(raw, dict):
                c.error(tag, "attributes", f"{what}.tag.attributes must be a mapping")
            else:
                attributes = {str(k): v for k, v in raw.items()}
            offset = c.vector(tag, "offset", (3,), f"{what}.tag", (0.0, 0.0, 0.0)) or offset
        color, color_name = c.color(m, "color", "green" if epc in targets else "grey", what)
        if color_name == "green" and (epc is None or epc not in targets):
            c.error(m, "color", f"{what}.color: only targets may be green (the colour baseline looks for green)")
        if epc is not None and size is not None:
            attributes.setdefault("shape", shape)
            attributes.setdefault("dimensions", [round(s, 4) for s in size])
            attributes.setdefault("color", color_name)
        mass = c.number(m, "mass", 0.1, what, 0.005, 2.0) or 0.1
        yaw = math.radians(c.number(m, "yaw_deg", 0.0, what, -360, 360) or 0.0)
        if size is None or pos is None:
            continue
        z = pos[2] if len(pos) == 3 else None
        out.append(
            ObjectSpec(name, shape, size, (pos[0], pos[1], z), yaw, color, color_name, mass, epc, attributes, offset)
        )
    return out


def _occluders(c: _Checker, doc: dict, used: dict[str, str]) -> list[OccluderSpec]:
    out = []
    items = c.items(doc, "occluders")
    for i, (m, name) in enumerate(zip(items, _names(c, items, "occluders", "occluder", used), strict=True)):
        what = f"occluders[{i}]"
        c.unknown_keys(m, _OCCLUDER_KEYS, what)
        kind = c.string(m, "kind", "box", what, ("box", "divider")) or "box"
        default = (0.02, 0.30, 0.25) if kind == "divider" else None
        size = c.vector(m, "size", (3,), what, default, positive=True)
        pos = c.vector(m, "position", (2,), what)
        _on_table(c, m, "position", pos, what)
        yaw = math.radians(c.number(m, "yaw_deg", 0.0, what, -360, 360) or 0.0)
        color, _ = c.color(m, "color", "cardboard", what)
        if size is not None and pos is not None:
            out.append(OccluderSpec(name, kind, (size[0], size[1], size[2]), (pos[0], pos[1]), yaw, color))
    return out


def _covers(c: _Checker, doc: dict, used: dict[str, str]) -> list[CoverSpec]:
    out = []
    items = c.items(doc, "covers")
    for i, (m, name) in enumerate(zip(items, _names(c, items, "covers", "cover", used), strict=True)):
        what = f"covers[{i}]"
        c.unknown_keys(m, _COVER_KEYS, what)
        size = c.vector(m, "size", (2,), what, (0.30, 0.24), positive=True)
        pos = c.vector(m, "position", (2,), what)
        _on_table(c, m, "position", pos, what)
        yaw = math.radians(c.number(m, "yaw_deg", 0.0, what, -360, 360) or 0.0)
        segments = c.integer(m, "segments", 6, what, 2, 20)
        thickness = c.number(m, "thickness", 0.004, what, 0.001, 0.02) or 0.004
        color, _ = c.color(m, "color", "beige", what)
        if size is not None and pos is not None:
            out.append(CoverSpec(name, (size[0], size[1]), (pos[0], pos[1]), yaw, segments, thickness, color))
    return out


def _piles(c: _Checker, doc: dict, used: dict[str, str], object_names: set[str]) -> list[PileSpec]:
    out = []
    items = c.items(doc, "piles")
    for i, (m, name) in enumerate(zip(items, _names(c, items, "piles", "pile", used), strict=True)):
        what = f"piles[{i}]"
        c.unknown_keys(m, _PILE_KEYS, what)
        around = c.string(m, "around", "", what) or None
        center = c.vector(m, "center", (2,), what, () if around else None)
        if around is not None and around not in object_names:
            c.error(m, "around", f"{what}.around: no object named '{around}'")
        if around is not None and "center" in m:
            c.error(m, "center", f"{what}: give either 'center' or 'around', not both")
        if center:
            _on_table(c, m, "center", center, what)
        count = c.integer(m, "count", 5, what, 1, 40)
        radius = c.number(m, "radius", 0.07, what, 0.0, 0.3) or 0.07
        raw_shapes = m.get("shapes", list(SHAPES))
        if not isinstance(raw_shapes, list) or not raw_shapes or any(s not in SHAPES for s in raw_shapes):
            c.error(m, "shapes", f"{what}.shapes must be a non-empty list of: {', '.join(SHAPES)}")
            raw_shapes = list(SHAPES)
        size_range = c.vector(m, "size_range", (2,), what, (0.03, 0.06), positive=True) or (0.03, 0.06)
        if size_range[0] > size_range[1] or size_range[1] > 0.08:
            c.error(m, "size_range", f"{what}.size_range must be [low, high] with low <= high <= 0.08 m")
            size_range = (0.03, 0.06)
        out.append(
            PileSpec(
                name,
                (center[0], center[1]) if center else None,
                around,
                count,
                radius,
                tuple(raw_shapes),
                (size_range[0], size_range[1]),
            )
        )
    return out


def _bins(c: _Checker, doc: dict, used: dict[str, str]) -> list[BinSpec]:
    out = []
    items = c.items(doc, "bins")
    for i, (m, name) in enumerate(zip(items, _names(c, items, "bins", "bin", used), strict=True)):
        what = f"bins[{i}]"
        c.unknown_keys(m, _BIN_KEYS, what)
        size = c.vector(m, "size", (3,), what, (0.22, 0.22, 0.10), positive=True)
        pos = c.vector(m, "position", (2,), what)
        _on_table(c, m, "position", pos, what)
        wall = c.number(m, "wall", 0.01, what, 0.002, 0.05) or 0.01
        color, _ = c.color(m, "color", "blue", what)
        if size is not None and pos is not None:
            out.append(BinSpec(name, (size[0], size[1], size[2]), (pos[0], pos[1]), wall, color))
    return out


def _rf(c: _Checker, doc: dict) -> RFModel:
    m = c.mapping(doc, "rf", "rf", _RF_KEYS)
    if not m:
        return RFModel()
    base = RFModel()
    antennas = base.antennas
    if "antennas" in m:
        raw = m["antennas"]
        ok = isinstance(raw, list) and len(raw) >= 4
        ok = ok and all(isinstance(a, list) and len(a) == 3 and all(isinstance(v, int | float) for v in a) for a in raw)
        if ok:
            antennas = tuple((float(a[0]), float(a[1]), float(a[2])) for a in raw)
        else:
            c.error(m, "antennas", "rf.antennas must be a list of at least 4 [x, y, z] positions")
    bias = c.vector(m, "outlier_bias", (2,), "rf", base.outlier_bias) or base.outlier_bias
    return RFModel(
        antennas=antennas,
        range_noise=c.number(m, "range_noise", base.range_noise, "rf", 1e-5, 1.0) or base.range_noise,
        antenna_miss_rate=c.number(m, "antenna_miss_rate", base.antenna_miss_rate, "rf", 0.0, 0.9) or 0.0,
        read_miss_rate=c.number(m, "read_miss_rate", base.read_miss_rate, "rf", 0.0, 0.9) or 0.0,
        outlier_rate=c.number(m, "outlier_rate", base.outlier_rate, "rf", 0.0, 0.9) or 0.0,
        outlier_bias=(bias[0], bias[1]),
        min_antennas=c.integer(m, "min_antennas", base.min_antennas, "rf", 3, len(antennas)),
    )


def parse_scenario(doc: Any, source: str = "<scenario>") -> ScenarioSpec:
    """Validate a parsed scenario document; raise one :class:`InputError` listing every problem."""
    c = _Checker(source)
    if not isinstance(doc, dict):
        raise InputError(Problem(source, 1, 1, "a scenario must be a YAML mapping"))
    c.unknown_keys(doc, _TOP_KEYS, "the scenario")
    name = c.string(doc, "name", Path(source).stem, "scenario") or "scenario"
    description = doc.get("description", "")
    if not isinstance(description, str):
        c.error(doc, "description", "description must be a string")
        description = ""

    if "generated" in doc and not isinstance(doc["generated"], dict):
        c.error(doc, "generated", "generated must be a mapping (what the generator recorded; the world ignores it)")
    robot = c.mapping(doc, "robot", "robot", {"start_joints"}) or {}
    start = c.vector(robot, "start_joints", (6,), "robot", DEFAULT_START_JOINTS) or DEFAULT_START_JOINTS
    lo, hi = UR5E.lower_limits, UR5E.upper_limits
    if np.any(np.array(start) < lo) or np.any(np.array(start) > hi):
        c.error(robot, "start_joints", "robot.start_joints is outside the UR5e joint limits")
        start = DEFAULT_START_JOINTS

    cam = c.mapping(doc, "camera", "camera", {"width", "height", "hfov_deg", "depth_noise"}) or {}
    camera = CameraSpec(
        width=c.integer(cam, "width", 320, "camera", 16, 1920),
        height=c.integer(cam, "height", 240, "camera", 16, 1080),
        hfov_deg=c.number(cam, "hfov_deg", 65.0, "camera", 10.0, 120.0) or 65.0,
        depth_noise=c.number(cam, "depth_noise", 0.0, "camera", 0.0, 0.05) or 0.0,
    )

    raw_targets = doc.get("targets", [])
    targets: list[str] = []
    if not isinstance(raw_targets, list) or any(not isinstance(t, str) for t in raw_targets):
        c.error(doc, "targets", "targets must be a list of EPC strings")
    else:
        targets = list(raw_targets)

    used: dict[str, str] = {}
    objects = _objects(c, doc, used, set(targets))
    known_epcs = {o.epc for o in objects if o.epc}
    if isinstance(raw_targets, list):
        for i, t in enumerate(targets):
            if t not in known_epcs:
                c.error(raw_targets, i, f"targets[{i}]: no object carries a tag with EPC '{t}'")
    occluders = _occluders(c, doc, used)
    covers = _covers(c, doc, used)
    piles = _piles(c, doc, used, {o.name for o in objects})
    bins = _bins(c, doc, used)
    area = c.mapping(doc, "set_aside", "set_aside", _AREA_KEYS) or {}
    aside_pos = c.vector(area, "position", (2,), "set_aside", (-0.30, 0.45)) or (-0.30, 0.45)
    _on_table(c, area, "position", aside_pos, "set_aside")
    aside_size = c.vector(area, "size", (2,), "set_aside", (0.16, 0.20), positive=True) or (0.16, 0.20)
    rf = _rf(c, doc)
    if c.problems:
        raise InputError(c.problems)
    return ScenarioSpec(
        name=name,
        source=source,
        description=description,
        start_joints=tuple(start),
        camera=camera,
        rf=rf,
        targets=tuple(targets),
        objects=tuple(objects),
        occluders=tuple(occluders),
        covers=tuple(covers),
        piles=tuple(piles),
        bins=tuple(bins),
        set_aside=AreaSpec("set_aside", (aside_pos[0], aside_pos[1]), (aside_size[0], aside_size[1])),
    )


def load_scenario(scenario: str | Path | dict) -> ScenarioSpec:
    """A scenario file path, a bundled scenario's name (``single_target``) or repository path
    (``sim/scenarios/single_target.yaml``, found in the installed package too), or a parsed dict."""
    if isinstance(scenario, dict):
        return parse_scenario(scenario, str(scenario.get("name", "<generated>")))
    path = Path(scenario)
    if not path.exists():
        path = bundled.find(str(scenario), "scenario") or path
    return parse_scenario(load(path), str(path))

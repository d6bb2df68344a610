"""Evaluation suites: systems x scenarios x seeds, read from YAML and expanded into trial specs.

A suite file (built-in ones live in ``rfgrasp_bt/eval/suites/``)::

    suite: paper
    seeds: 10                      # seeds 0..9, or an explicit list
    limits: {max_grasp_attempts: 10, exploration_budget: 5.0}   # TaskLimits, optional
    run_limits: {max_ticks: 20000}                               # tree runner limits, optional
    systems:
      rfgrasp: {label: RF-Grasp, tree: trees/single_target.yaml}
      baseline: {label: Baseline, tree: trees/baseline_single_target.yaml}
    scenarios:
      - name: M0N5
        generate: {occlusions: 0, distractors: 5, target_occlusion: partial}
      - name: soft_cover
        file: sim/scenarios/soft_cover.yaml
        tree: trees/soft_cover.yaml      # or {system: tree}; overrides the system's tree here
        systems: [rfgrasp]               # which systems run this scenario (default: all)
        success: target_lifted           # or targets_in_place
        limits: {exploration_budget: 15}  # overrides the suite's limits here

Every system runs every scenario it is listed for with the same seeds, so both systems see the same
worlds and initial poses. A tree or scenario file is found relative to the suite file's folder, else
among the bundled ones by name (``single_target``) or repository path (``trees/single_target.yaml``,
see :mod:`rfgrasp_bt.bundled`). Every problem is reported at once as ``path:line:col: message``.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

from .. import bundled, yamlpos
from ..config import TaskLimits
from ..errors import InputError, Problem
from ..inputcheck import Checker
from .spec import TrialSpec

__all__ = [
    "Suite",
    "SystemDef",
    "ScenarioDef",
    "load_suite",
    "builtin_suites",
    "parse_filters",
    "project_path",
]

TRIAL_KINDS = ("tree", "synthetic")
SUCCESS_KINDS = ("target_lifted", "targets_in_place")
RUN_LIMIT_KEYS = {"max_ticks": int, "max_sim_time": float, "max_wall_time": float}
_TOP_KEYS = {"suite", "description", "seeds", "limits", "run_limits", "systems", "scenarios"}
_SYSTEM_KEYS = {"label", "kind", "tree", "parameters", "success"}
_SCENARIO_KEYS = {"name", "generate", "file", "tree", "systems", "parameters", "success", "limits"}
_GENERATE_KEYS = {"occlusions": int, "distractors": int, "target_occlusion": str, "start": str}
# rfgrasp_bt.sim.scenarios.START_KINDS and .stress.STRESS_KINDS, without importing the simulator
_START_KINDS = ("hidden", "fixed")
STRESS_KINDS = ("single_target", "soft_cover", "multi_pile", "prioritized_sorting")


@dataclass(frozen=True)
class SystemDef:
    key: str
    label: str
    kind: str = "tree"
    tree: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    success: str = "target_lifted"


@dataclass(frozen=True)
class ScenarioDef:
    name: str
    scenario: dict[str, Any]
    systems: tuple[str, ...]
    trees: dict[str, str] = field(default_factory=dict)
    parameters: dict[str, Any] = field(default_factory=dict)
    success: str | None = None
    #: The suite's limits with this scenario's overrides; empty when it has none.
    limits: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    seeds: tuple[int, ...]
    systems: dict[str, SystemDef]
    scenarios: tuple[ScenarioDef, ...]
    limits: dict[str, Any]
    run_limits: dict[str, Any]
    source: str

    def trials(self, seeds: int | None = None, filters: list[tuple[str, str]] | None = None) -> list[TrialSpec]:
        """Every trial, seed-major (a partial sweep covers every scenario), optionally filtered.

        ``seeds`` replaces the suite's seeds with ``0..seeds-1``.
        """
        seed_list = tuple(range(seeds)) if seeds is not None else self.seeds
        specs = []
        for seed in seed_list:
            for sc in self.scenarios:
                for key in sc.systems:
                    system = self.systems[key]
                    spec = TrialSpec(
                        suite=self.name,
                        system=key,
                        label=system.label,
                        kind=system.kind,
                        scenario_name=sc.name,
                        scenario=sc.scenario,
                        seed=seed,
                        tree=sc.trees.get(key, system.tree),
                        parameters={**system.parameters, **sc.parameters},
                        limits=sc.limits or self.limits,
                        run_limits=self.run_limits,
                        success=sc.success or system.success,
                    )
                    if _matches(spec, filters or []):
                        specs.append(spec)
        return specs


def builtin_suites() -> list[str]:
    folder = resources.files("rfgrasp_bt.eval").joinpath("suites")
    return sorted(p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))


def _suite_path(name_or_path: str) -> Path:
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return path
    builtin = resources.files("rfgrasp_bt.eval").joinpath("suites", f"{name_or_path}.yaml")
    if builtin.is_file():
        return Path(str(builtin))
    choices = ", ".join(builtin_suites())
    raise InputError(Problem(name_or_path, 1, 1, f"no such suite file or built-in suite (built-in: {choices})"))


def load_suite(name_or_path: str | Path) -> Suite:
    """Read a built-in suite by name or a suite YAML file; raise :class:`InputError` with every problem."""
    path = _suite_path(str(name_or_path))
    data = yamlpos.load(path)
    return _Validator(path).suite(data)


def parse_filters(patterns: list[str] | tuple[str, ...]) -> list[tuple[str, str]]:
    """``key=glob`` (key: system, scenario or seed) or a bare glob over ``system/scenario/seed``."""
    parsed = []
    for pattern in patterns:
        key, sep, glob = pattern.partition("=")
        if not sep:
            key, glob = "id", pattern
        if key not in ("id", "system", "scenario", "seed"):
            raise ValueError(f"bad filter {pattern!r}: use system=GLOB, scenario=GLOB, seed=GLOB or a bare GLOB")
        parsed.append((key, glob))
    return parsed


def project_path(path: str) -> Path:
    """A spec's tree or scenario file on whichever machine runs the trial (:func:`rfgrasp_bt.bundled.locate`)."""
    return bundled.locate(path)


def _matches(spec: TrialSpec, filters: list[tuple[str, str]]) -> bool:
    values = {
        "system": spec.system,
        "scenario": spec.scenario_name,
        "seed": str(spec.seed),
        "id": f"{spec.system}/{spec.scenario_name}/{spec.seed}",
    }
    return all(fnmatch.fnmatchcase(values[key], glob) for key, glob in filters)


class _Validator(Checker):
    """Checks one parsed suite document, collecting problems with their positions."""

    def __init__(self, path: Path) -> None:
        super().__init__(str(path))
        self.path = path

    problem = Checker.error
    at = Checker.error_at

    def mapping(self, container: Any, key: Any, what: str) -> dict[str, Any] | None:
        value = container.get(key)
        if value is None:
            return None
        if not isinstance(value, dict):
            self.problem(container, key, f"{what} must be a mapping, got {type(value).__name__}")
            return None
        return value

    def string(self, node: dict[str, Any], key: str, what: str, required: bool = False) -> str | None:
        if key not in node:
            if required:
                self.at(node, f"{what} needs '{key}'")
            return None
        value = node[key]
        if not isinstance(value, str) or not value:
            self.problem(node, key, f"'{key}' must be a non-empty string")
            return None
        return value

    def resolve(self, node: Any, key: Any, relative: str, kind: bundled.Kind = "tree") -> str | None:
        """The portable name of a tree or scenario file (trial ids do not depend on where anything is)."""
        found = bundled.resolve(relative, kind, (self.path.parent,))
        if found is not None:
            return bundled.portable(found)
        self.problem(
            node,
            key,
            f"file not found: {relative} (looked in {self.path.parent} and the bundled {kind}s: "
            f"{', '.join(bundled.names(kind))})",
        )
        return None

    def suite(self, data: Any) -> Suite:
        if not isinstance(data, dict):
            self.at(data, "a suite file must be a mapping with 'suite', 'seeds', 'systems' and 'scenarios'")
            raise InputError(self.problems)
        self.unknown_keys(data, _TOP_KEYS, "a suite")
        name = self.string(data, "suite", "the suite", required=True) or self.path.stem
        description = self.string(data, "description", "the suite") or ""
        seeds = self.seeds(data)
        limits = self.limits(data)
        run_limits = self.run_limits(data)
        systems = self.systems(data)
        scenarios = self.scenarios(data, systems, limits)
        if self.problems:
            raise InputError(self.problems)
        return Suite(name, description, seeds, systems, scenarios, limits, run_limits, str(self.path))

    def seeds(self, data: dict[str, Any]) -> tuple[int, ...]:
        if "seeds" not in data:
            self.at(data, "the suite needs 'seeds' (a count, or a list of seeds)")
            return ()
        value = data["seeds"]
        if isinstance(value, int) and not isinstance(value, bool) and value > 0:
            return tuple(range(value))
        if isinstance(value, list) and value and all(isinstance(s, int) and not isinstance(s, bool) for s in value):
            if len(set(value)) != len(value):
                self.problem(data, "seeds", "'seeds' lists a seed twice")
            return tuple(value)
        self.problem(data, "seeds", "'seeds' must be a positive integer or a non-empty list of integers")
        return ()

    def limits(self, data: dict[str, Any], base: dict[str, Any] | None = None) -> dict[str, Any]:
        """TaskLimits fields over ``base`` (the suite's limits, for a scenario) or the paper's defaults."""
        defaults = base if base is not None else {f.name: f.default for f in fields(TaskLimits)}
        node = self.mapping(data, "limits", "'limits'")
        if node is None:
            return defaults
        self.unknown_keys(node, set(defaults), "'limits'")
        out = dict(defaults)
        for key, default in defaults.items():
            if key in node:
                value = node[key]
                if not isinstance(value, int | float) or isinstance(value, bool) or value <= 0:
                    self.problem(node, key, f"'{key}' must be a positive number")
                else:
                    out[key] = type(default)(value)
        return out

    def run_limits(self, data: dict[str, Any]) -> dict[str, Any]:
        node = self.mapping(data, "run_limits", "'run_limits'")
        if node is None:
            return {}
        self.unknown_keys(node, set(RUN_LIMIT_KEYS), "'run_limits'")
        out: dict[str, Any] = {}
        for key, kind in RUN_LIMIT_KEYS.items():
            if key in node:
                value = node[key]
                if not isinstance(value, int | float) or isinstance(value, bool) or value <= 0:
                    self.problem(node, key, f"'{key}' must be a positive number")
                else:
                    out[key] = kind(value)
        return out

    def systems(self, data: dict[str, Any]) -> dict[str, SystemDef]:
        node = self.mapping(data, "systems", "'systems'")
        if node is None:
            if "systems" not in data:
                self.at(data, "the suite needs 'systems' (a mapping of system name to its definition)")
            return {}
        if not node:
            self.problem(data, "systems", "'systems' is empty")
        systems = {}
        for key, value in node.items():
            if not isinstance(value, dict):
                self.problem(node, key, f"system '{key}' must be a mapping")
                continue
            self.unknown_keys(value, _SYSTEM_KEYS, f"system '{key}'")
            kind = value.get("kind", "tree")
            if kind not in TRIAL_KINDS:
                self.unknown_choice(value, "kind", "trial kind", TRIAL_KINDS)
            tree_rel = self.string(value, "tree", f"system '{key}'")
            # An unresolved tree is reported once, here, and kept so scenarios do not report it again.
            tree = (self.resolve(value, "tree", tree_rel) or tree_rel) if tree_rel else None
            params = self.mapping(value, "parameters", "'parameters'") or {}
            success = value.get("success", "target_lifted")
            if success not in SUCCESS_KINDS:
                self.unknown_choice(value, "success", "success criterion", SUCCESS_KINDS)
            systems[str(key)] = SystemDef(
                str(key), self.string(value, "label", "system") or str(key), kind, tree, dict(params), success
            )
        return systems

    def scenarios(
        self, data: dict[str, Any], systems: dict[str, SystemDef], base: dict[str, Any]
    ) -> tuple[ScenarioDef, ...]:
        node = data.get("scenarios")
        if not isinstance(node, list) or not node:
            if "scenarios" in data:
                self.problem(data, "scenarios", "'scenarios' must be a non-empty list")
            else:
                self.at(data, "the suite needs 'scenarios' (a list)")
            return ()
        out: list[ScenarioDef] = []
        names: set[str] = set()
        for i, item in enumerate(node):
            if not isinstance(item, dict):
                self.problem(node, i, "a scenario must be a mapping with 'name' and 'generate' or 'file'")
                continue
            self.unknown_keys(item, _SCENARIO_KEYS, "a scenario")
            name = self.string(item, "name", "a scenario", required=True)
            if name in names:
                self.problem(item, "name", f"scenario name '{name}' is used twice")
            names.add(name or "")
            scenario = self.scenario_source(item)
            runs_on = self.scenario_systems(item, systems)
            trees = self.scenario_trees(item, runs_on)
            params = self.mapping(item, "parameters", "'parameters'") or {}
            success = item.get("success")
            if success is not None and success not in SUCCESS_KINDS:
                self.unknown_choice(item, "success", "success criterion", SUCCESS_KINDS)
            for key in runs_on:
                system = systems.get(key)
                if system is not None and system.kind == "tree" and key not in trees and system.tree is None:
                    self.at(
                        item, f"system '{key}' has no tree for scenario '{name}' (give 'tree' here or on the system)"
                    )
            limits = self.limits(item, base) if "limits" in item else {}
            out.append(ScenarioDef(name or "", scenario or {}, runs_on, trees, dict(params), success, limits))
        return tuple(out)

    def scenario_source(self, item: dict[str, Any]) -> dict[str, Any] | None:
        if ("generate" in item) == ("file" in item):
            self.at(item, "a scenario needs exactly one of 'generate' (the paper's generator) or 'file'")
            return None
        if "file" in item:
            rel = self.string(item, "file", "a scenario")
            resolved = self.resolve(item, "file", rel, "scenario") if rel else None
            return {"file": resolved} if resolved else None
        gen = self.mapping(item, "generate", "'generate'")
        if gen is None:
            return None
        if "stress" in gen:
            self.unknown_keys(gen, {"stress"}, "'generate' (a stress scene)")
            if gen["stress"] not in STRESS_KINDS:
                self.unknown_choice(gen, "stress", "stress kind", STRESS_KINDS)
                return None
            return {"generate": {"stress": gen["stress"]}}
        self.unknown_keys(gen, set(_GENERATE_KEYS), "'generate'")
        out: dict[str, Any] = {}
        for key, kind in _GENERATE_KEYS.items():
            if key not in gen:
                if key not in ("target_occlusion", "start"):
                    self.at(gen, f"'generate' needs '{key}'")
                continue
            value = gen[key]
            if kind is int and (not isinstance(value, int) or isinstance(value, bool) or value < 0):
                self.problem(gen, key, f"'{key}' must be a non-negative integer")
            elif key == "target_occlusion" and value not in ("partial", "full"):
                self.problem(gen, key, "'target_occlusion' must be 'partial' or 'full'")
            elif key == "start" and value not in _START_KINDS:
                self.problem(gen, key, f"'start' must be one of {', '.join(_START_KINDS)} (got {value!r})")
            else:
                out[key] = value
        out.setdefault("target_occlusion", "partial")
        # A fully occluded target is never seen by the colour baseline: only the fixed-start layout has one.
        out.setdefault("start", "hidden" if out["target_occlusion"] == "partial" else "fixed")
        if out["start"] == "hidden" and out["target_occlusion"] == "full":
            self.problem(gen, "target_occlusion", "start: hidden places a partially occluded target; use start: fixed")
        if out["target_occlusion"] == "full" and out.get("occlusions") == 0:
            self.problem(gen, "target_occlusion", "a fully occluded target needs at least one occlusion")
        return {"generate": out}

    def scenario_systems(self, item: dict[str, Any], systems: dict[str, SystemDef]) -> tuple[str, ...]:
        if "systems" not in item:
            return tuple(systems)
        value = item["systems"]
        if not isinstance(value, list) or not value:
            self.problem(item, "systems", "'systems' must be a non-empty list of system names")
            return ()
        for i, key in enumerate(value):
            if key not in systems:
                self.unknown_choice(value, i, "system", list(systems))
        return tuple(k for k in value if k in systems)

    def scenario_trees(self, item: dict[str, Any], runs_on: tuple[str, ...]) -> dict[str, str]:
        if "tree" not in item:
            return {}
        value = item["tree"]
        if isinstance(value, str):
            resolved = self.resolve(item, "tree", value)
            return {key: resolved for key in runs_on} if resolved else {}
        if isinstance(value, dict):
            trees = {}
            for key, rel in value.items():
                if key not in runs_on:
                    self.error_at_key(value, key, f"'{key}' does not run this scenario")
                elif not isinstance(rel, str):
                    self.problem(value, key, "a tree must be a file path")
                elif (resolved := self.resolve(value, key, rel)) is not None:
                    trees[str(key)] = resolved
            return trees
        self.problem(item, "tree", "'tree' must be a file path or a mapping of system name to file path")
        return {}

"""Turn a validated :class:`TreeDocument` into a py_trees tree, with namespaces and remapping applied.

Blackboard layout: the main tree's keys live at ``/key``; each subtree instance gets a namespace
``/<parent namespace>/<instance name>`` in which its own keys live, except the parameters that
``with:`` remaps to a ``{key}`` of the including file: those *are* the caller's entries (BT.CPP's
port remapping), so reads and writes go straight through. ``for_each`` binds its ``as`` key in the
enclosing namespace. Parameter values (defaults, ``--set`` overrides, literal ``with:`` values) are
the initial blackboard; decorator parameters written as ``"{parameter}"`` are fixed here, when the
tree is built.
"""

from __future__ import annotations

import copy
import operator
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import OneShotPolicy, ParallelPolicy

from ..errors import InputError, Problem
from ..inputcheck import did_you_mean
from ..skill import REQUIRED, BlackboardRef
from ..yamlpos import load_text
from .behaviours import CompareEntries, CopyEntry, ForEach, SimSleep, SimTimeout
from .composites import IfThenElse, Switch, ThresholdParallel
from .nodes import canonical
from .spec import NodeSpec, Ref, TreeDocument
from .typecheck import coerce_literal, literal_problem

__all__ = ["BuiltTree", "build_tree", "resolve_parameters", "parse_assignments"]

_STATUS_DECORATORS: dict[str, type[py_trees.decorators.Decorator]] = {
    "inverter": py_trees.decorators.Inverter,
    "until_success": py_trees.decorators.FailureIsRunning,
    "until_failure": py_trees.decorators.SuccessIsRunning,
    "failure_is_success": py_trees.decorators.FailureIsSuccess,
    "success_is_failure": py_trees.decorators.SuccessIsFailure,
    "failure_is_running": py_trees.decorators.FailureIsRunning,
    "success_is_running": py_trees.decorators.SuccessIsRunning,
    "running_is_success": py_trees.decorators.RunningIsSuccess,
    "running_is_failure": py_trees.decorators.RunningIsFailure,
    "pass_through": py_trees.decorators.PassThrough,
}

_OPERATORS: dict[str, Callable[[Any, Any], bool]] = {
    "equals": operator.eq,
    "not_equals": operator.ne,
    "less": operator.lt,
    "less_equal": operator.le,
    "greater": operator.gt,
    "greater_equal": operator.ge,
}

_SYMBOLS = {"equals": "==", "not_equals": "!=", "less": "<", "less_equal": "<=", "greater": ">", "greater_equal": ">="}
_LEAVES = ("always_success", "always_failure", "sleep", "set_blackboard")

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


@dataclass
class BuiltTree:
    """A ready-to-tick tree and the blackboard values it starts from."""

    document: TreeDocument
    tree: py_trees.trees.BehaviourTree
    parameters: dict[str, Any]
    initial_blackboard: dict[str, Any]
    #: every absolute blackboard key the tree's nodes use
    keys: set[str] = field(default_factory=set)

    @property
    def root(self) -> py_trees.behaviour.Behaviour:
        return self.tree.root

    def reset_blackboard(self) -> None:
        """Forget what an earlier run wrote to this tree's keys, then write the initial values."""
        for key in self.keys | set(self.initial_blackboard):
            py_trees.blackboard.Blackboard.unset(key)
        for key, value in self.initial_blackboard.items():
            py_trees.blackboard.Blackboard.set(key, copy.deepcopy(value))


def parse_assignments(items: Sequence[str]) -> dict[str, str]:
    """``["key=value", ...]`` (the CLI's ``--set``) as a mapping of unparsed values."""
    result: dict[str, str] = {}
    problems = []
    for index, item in enumerate(items, start=1):
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            problems.append(Problem("--set", index, 1, f"expected key=value, got {item!r}"))
            continue
        result[name.strip()] = value
    if problems:
        raise InputError(problems)
    return result


def resolve_parameters(
    document: TreeDocument,
    values: Mapping[str, Any] | None = None,
    *,
    from_text: bool = False,
    require_all: bool = True,
) -> dict[str, Any]:
    """The tree's parameter values: defaults overridden by ``values`` (parsed by declared type if text).

    ``require_all=False`` leaves out parameters that have neither a default nor a value (``show``).
    """
    values = dict(values or {})
    path = str(document.path)
    problems = []
    result: dict[str, Any] = {}
    for name in values:
        if name not in document.parameters:
            names = list(document.parameters)
            hint = did_you_mean(name, names)
            listed = ", ".join(names) or "none"
            problems.append(Problem(path, 1, 1, f"unknown parameter '{name}'{hint} (parameters: {listed})"))
    for name, spec in document.parameters.items():
        line, col = (spec.source.line, spec.source.col) if spec.source else (1, 1)
        if name not in values:
            if spec.required and require_all:
                problems.append(Problem(path, line, col, f"parameter '{name}' has no default: give it with --set"))
            elif not spec.required:
                result[name] = copy.deepcopy(spec.default)
            continue
        raw = values[name]
        try:
            value = _parse_text(raw, spec.type_name) if from_text and isinstance(raw, str) else raw
        except ValueError as exc:
            problems.append(Problem(path, line, col, f"parameter '{name}' = {raw!r}: {exc}"))
            continue
        issue = literal_problem(value, spec.type)
        if issue is not None:
            problems.append(Problem(path, line, col, f"parameter '{name}' = {raw!r}: {issue}"))
            continue
        result[name] = coerce_literal(value, spec.type)
    if problems:
        raise InputError(problems)
    return result


def _parse_text(text: str, type_name: str) -> Any:
    if type_name == "str":
        return text
    if type_name == "int":
        return int(text)
    if type_name == "float":
        return float(text)
    if type_name == "bool":
        if text.lower() in _TRUE:
            return True
        if text.lower() in _FALSE:
            return False
        raise ValueError("expected true or false")
    try:
        return load_text(text, "--set")
    except InputError as exc:
        raise ValueError(exc.problems[0].message) from None


def build_tree(document: TreeDocument, parameters: Mapping[str, Any] | None = None) -> BuiltTree:
    """Build the py_trees tree; ``parameters`` override the defaults (already typed values)."""
    values = resolve_parameters(document, parameters)
    builder = _Builder()
    scope = _Scope("", {})
    for name, value in values.items():
        builder.initial[scope.key(name)] = value
    root = builder.node(document.root, scope)
    if builder.problems:
        raise InputError(builder.problems)
    return BuiltTree(document, py_trees.trees.BehaviourTree(root), values, builder.initial, builder.keys)


@dataclass(frozen=True)
class _Scope:
    namespace: str
    remapped: dict[str, str]  # local key -> absolute key of the caller

    def key(self, local: str) -> str:
        return self.remapped.get(local, f"{self.namespace}/{local}")


class _Builder:
    def __init__(self) -> None:
        self.initial: dict[str, Any] = {}
        self.keys: set[str] = set()
        self.namespaces: set[str] = set()
        self.problems: list[Problem] = []

    def absolute(self, ref: Ref, scope: _Scope) -> str:
        key = scope.key(ref.key)
        self.keys.add(key)
        return key

    def problem(self, spec: NodeSpec, message: str) -> None:
        source = spec.source
        where = (source.path, source.line, source.col) if source else ("<tree>", 1, 1)
        self.problems.append(Problem(*where, message))

    def fixed(self, value: Any, spec: NodeSpec, scope: _Scope, what: str) -> Any:
        """A decorator parameter: a literal, or a parameter's value at build time, range-checked."""
        if not isinstance(value, Ref):
            return value
        key = scope.key(value.key)
        if key not in self.initial:
            self.problem(
                spec,
                f"'{spec.type_name}.{what}' = '{value}' needs a value when the tree is built, but the caller "
                f"remaps it to '{key}', which is only written while the tree runs",
            )
            return 1  # a placeholder: build_tree raises with the problems
        resolved = self.initial[key]
        node_type = canonical(spec.kind)
        issue = node_type.params[what].range_problem(f"'{spec.type_name}.{what}'", resolved) if node_type else None
        if issue is not None:
            self.problem(spec, f"{issue} (from parameter '{value.key}')")
            return 1
        return resolved

    def namespace(self, parent: str, name: str) -> str:
        base = f"{parent}/{re.sub(r'[^A-Za-z0-9_]+', '_', name).strip('_') or 'subtree'}"
        candidate, index = base, 2
        while candidate in self.namespaces:
            candidate, index = f"{base}_{index}", index + 1
        self.namespaces.add(candidate)
        return candidate

    def node(self, spec: NodeSpec, scope: _Scope) -> py_trees.behaviour.Behaviour:
        kind, p = spec.kind, spec.params
        if kind == "skill":
            assert spec.skill is not None
            bindings = {
                port: BlackboardRef(self.absolute(value, scope)) if isinstance(value, Ref) else copy.deepcopy(value)
                for port, value in p.items()
            }
            return spec.skill(name=spec.name, bindings=bindings)
        if kind == "subtree":
            return self.subtree(spec, scope)
        if kind in _LEAVES:
            return self.leaf(spec, scope)
        if kind == "condition":
            key = self.absolute(p["key"], scope)
            if p["operator"] == "exists":
                return py_trees.behaviours.CheckBlackboardVariableExists(name=spec.name, variable_name=key)
            if isinstance(p["value"], Ref):
                other, symbol = self.absolute(p["value"], scope), _SYMBOLS[p["operator"]]
                return CompareEntries(spec.name, key, other, _OPERATORS[p["operator"]], symbol)
            check = py_trees.common.ComparisonExpression(key, p["value"], _OPERATORS[p["operator"]])
            return py_trees.behaviours.CheckBlackboardVariableValue(name=spec.name, check=check)
        if kind == "for_each":
            return self.for_each(spec, scope)
        children = [self.node(child, scope) for child in spec.children]
        if kind == "sequence":
            return py_trees.composites.Sequence(name=spec.name, memory=p["memory"], children=children)
        if kind == "selector":
            return py_trees.composites.Selector(name=spec.name, memory=p["memory"], children=children)
        if kind in ("if_then_else", "while_do_else"):
            return IfThenElse(spec.name, children, reactive=kind == "while_do_else")
        if kind == "switch":
            return Switch(spec.name, self.absolute(p["key"], scope), p["cases"], children)
        if kind == "parallel" and (p["success_threshold"] is not None or p["failure_threshold"] is not None):
            success = self.fixed(p["success_threshold"], spec, scope, "success_threshold")
            failure = self.fixed(p["failure_threshold"], spec, scope, "failure_threshold")
            success, failure = (-1 if success is None else success), (1 if failure is None else failure)
            return ThresholdParallel(spec.name, children, success_threshold=success, failure_threshold=failure)
        if kind == "parallel":
            policy: ParallelPolicy.Base = (
                ParallelPolicy.SuccessOnAll(synchronise=p["synchronise"])
                if p["policy"] == "success_on_all"
                else ParallelPolicy.SuccessOnOne()
            )
            return py_trees.composites.Parallel(name=spec.name, policy=policy, children=children)
        (child,) = children
        if kind == "retry":
            attempts = int(self.fixed(p["attempts"], spec, scope, "attempts"))
            return py_trees.decorators.Retry(name=spec.name, child=child, num_failures=attempts)
        if kind == "repeat":
            count = int(self.fixed(p["count"], spec, scope, "count"))
            return py_trees.decorators.Repeat(name=spec.name, child=child, num_success=count)
        if kind == "timeout":
            seconds = float(self.fixed(p["seconds"], spec, scope, "seconds"))
            return SimTimeout(name=spec.name, child=child, duration=seconds)
        if kind == "wall_timeout":
            seconds = float(self.fixed(p["seconds"], spec, scope, "seconds"))
            return py_trees.decorators.Timeout(name=spec.name, child=child, duration=seconds)
        if kind == "delay":
            seconds = float(self.fixed(p["seconds"], spec, scope, "seconds"))
            wait = SimSleep(name=f"wait {seconds:g} s", seconds=seconds)
            return py_trees.composites.Sequence(name=spec.name, memory=True, children=[wait, child])
        if kind == "one_shot":
            policy_value = (
                OneShotPolicy.ON_SUCCESSFUL_COMPLETION if p["policy"] == "on_success" else OneShotPolicy.ON_COMPLETION
            )
            return py_trees.decorators.OneShot(name=spec.name, child=child, policy=policy_value)
        return _STATUS_DECORATORS[kind](name=spec.name, child=child)

    def leaf(self, spec: NodeSpec, scope: _Scope) -> py_trees.behaviour.Behaviour:
        kind, p = spec.kind, spec.params
        if kind == "always_success":
            return py_trees.behaviours.Success(name=spec.name)
        if kind == "always_failure":
            return py_trees.behaviours.Failure(name=spec.name)
        if kind == "sleep":
            return SimSleep(name=spec.name, seconds=float(self.fixed(p["seconds"], spec, scope, "seconds")))
        key = self.absolute(p["key"], scope)
        if isinstance(p["value"], Ref):
            return CopyEntry(spec.name, key, self.absolute(p["value"], scope))
        value = copy.deepcopy(p["value"])
        return py_trees.behaviours.SetBlackboardVariable(spec.name, key, lambda: copy.deepcopy(value), overwrite=True)

    def subtree(self, spec: NodeSpec, scope: _Scope) -> py_trees.behaviour.Behaviour:
        document = spec.subtree
        assert document is not None
        namespace = self.namespace(scope.namespace, spec.name)
        remapped: dict[str, str] = {}
        bindings: dict[str, Any] = spec.params["with"]
        child_scope = _Scope(namespace, remapped)
        for name in document.outputs:
            if name in bindings:
                remapped[name] = self.absolute(bindings[name], scope)
        for name, parameter in document.parameters.items():
            if name in bindings and isinstance(bindings[name], Ref):
                remapped[name] = self.absolute(bindings[name], scope)
                continue
            value = bindings.get(name, parameter.default)
            if value is not REQUIRED:
                self.initial[child_scope.key(name)] = copy.deepcopy(value)
        root = self.node(document.root, child_scope)
        return py_trees.decorators.PassThrough(name=spec.name, child=root)

    def for_each(self, spec: NodeSpec, scope: _Scope) -> py_trees.behaviour.Behaviour:
        variable: str = spec.params["as"]
        items = spec.params["items"]
        target = self.absolute(Ref(variable), scope)
        if isinstance(items, Ref):
            source = self.absolute(items, scope)
        else:
            source = f"{scope.namespace}/_{variable}_items"
            suffix = 2
            while source in self.initial:
                source, suffix = f"{scope.namespace}/_{variable}_items_{suffix}", suffix + 1
            self.initial[source] = list(items)
        (child_spec,) = spec.children
        child = self.node(child_spec, scope)
        return ForEach(name=spec.name, child=child, source_key=source, target_key=target)

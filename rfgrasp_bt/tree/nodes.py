"""The built-in node types of the tree language: their parameters, children and documentation.

One table drives validation (:mod:`.loader`), construction (:mod:`.build`), the JSON Schema
(:mod:`rfgrasp_bt.schema`) and the language reference. Every composite and decorator is a py_trees
class underneath or one of the BT.CPP control nodes py_trees lacks (:mod:`.composites`); the
simulated-time nodes and the entry comparisons are adapted py_trees classes (:mod:`.behaviours`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from ..skill import REQUIRED

__all__ = ["NodeParam", "NodeType", "BUILTIN_NODES", "ALIASES", "CONDITION_OPERATORS", "SPECIAL_PARAMS", "canonical"]


@dataclass(frozen=True)
class NodeParam:
    type: Any
    default: Any = REQUIRED
    doc: str = ""
    #: may be ``"{parameter}"``: resolved from the tree's parameters when the tree is built
    parameter_ref: bool = False
    #: may be a ``"{key}"`` read while the tree runs
    reads_entry: bool = False
    #: must be a ``"{key}"``: the node writes it
    writes_entry: bool = False
    #: the valid values, as a rule the user reads (">= 1") and its test
    rule: str = ""
    valid: Callable[[Any], bool] | None = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def range_problem(self, what: str, value: Any) -> str | None:
        """``"'retry.attempts' must be >= 1, got 0"``, or None when ``value`` is in range."""
        if self.valid is None or self.valid(value):
            return None
        return f"{what} must be {self.rule}, got {value!r}"


@dataclass(frozen=True)
class NodeType:
    name: str
    kind: Literal["composite", "decorator", "leaf", "subtree", "for_each"]
    doc: str
    params: dict[str, NodeParam] = field(default_factory=dict)
    #: how many children a composite takes, as text and test (None: one or more)
    arity: tuple[str, Callable[[int, dict[str, Any]], bool]] | None = None

    @property
    def children_key(self) -> str | None:
        """``children`` (a list) for composites, ``child`` (one node) for decorators and for_each."""
        if self.kind == "composite":
            return "children"
        if self.kind in ("decorator", "for_each"):
            return "child"
        return None


_MEMORY = NodeParam(bool, doc="true: resume at the running child; false: re-check from the first child every tick")


def _seconds(doc: str) -> NodeParam:
    return NodeParam(float, doc=doc, parameter_ref=True, rule="> 0", valid=lambda v: v > 0)


def _threshold(doc: str) -> NodeParam:
    rule, valid = ">= 1 or -1 (all)", lambda v: v is None or v >= 1 or v == -1
    return NodeParam(int, None, doc, parameter_ref=True, rule=rule, valid=valid)


_SECONDS = NodeParam(
    float, doc="seconds of simulated (world) time", parameter_ref=True, rule="> 0", valid=lambda v: v > 0
)


def _decorator(name: str, doc: str, **params: NodeParam) -> NodeType:
    return NodeType(name, "decorator", doc, dict(params))


_NODES = [
    NodeType("sequence", "composite", "Run children in order; fail as soon as one fails.", {"memory": _MEMORY}),
    NodeType("selector", "composite", "Try children in order; succeed as soon as one succeeds.", {"memory": _MEMORY}),
    NodeType(
        "parallel",
        "composite",
        "Tick all children every tick.",
        {
            "policy": NodeParam(
                Literal["success_on_all", "success_on_one"],
                "success_on_all",
                "succeed when all children have succeeded, or when one has",
            ),
            "synchronise": NodeParam(bool, True, "success_on_all: do not re-tick children that already succeeded"),
            "success_threshold": _threshold(
                "succeed once this many children have succeeded (-1: all); replaces policy"
            ),
            "failure_threshold": _threshold("fail once this many children have failed (-1: all; default 1)"),
        },
        arity=(
            "at least as many children as its thresholds",
            lambda n, params: all(
                not isinstance(params.get(t), int) or params[t] <= n for t in ("success_threshold", "failure_threshold")
            ),
        ),
    ),
    NodeType(
        "if_then_else",
        "composite",
        "Tick the condition (first child) once; then the second child if it succeeded, else the third.",
        arity=("2 or 3 children: condition, then, optional else", lambda n, _: n in (2, 3)),
    ),
    NodeType(
        "while_do_else",
        "composite",
        "Re-check the condition (first child) every tick: run the second child while it holds, else the third.",
        arity=("2 or 3 children: condition, do, optional else", lambda n, _: n in (2, 3)),
    ),
    NodeType(
        "switch",
        "composite",
        "Run the child whose case equals the entry (re-read every tick); the last child is the default.",
        {
            "key": NodeParam(Any, doc='the entry to switch on, as "{key}"', reads_entry=True),
            "cases": NodeParam(list, doc="the case values, one per child before the default"),
        },
        arity=(
            "one child per case plus a default child last",
            lambda n, params: not isinstance(params.get("cases"), list) or n == len(params["cases"]) + 1,
        ),
    ),
    _decorator(
        "retry",
        "Re-run the child after a failure, up to `attempts` tries in total.",
        attempts=NodeParam(int, doc="tries in total (>= 1)", parameter_ref=True, rule=">= 1", valid=lambda v: v >= 1),
    ),
    _decorator(
        "repeat",
        "Re-run the child after each success, `count` successes in total (-1: forever); fails when it fails.",
        count=NodeParam(
            int,
            doc="successes in total, -1 for forever",
            parameter_ref=True,
            rule=">= 1 or -1 (forever)",
            valid=lambda v: v >= 1 or v == -1,
        ),
    ),
    _decorator(
        "timeout",
        "Fail (and stop the child) when it runs longer than `seconds` of simulated time.",
        seconds=_SECONDS,
    ),
    _decorator(
        "wall_timeout",
        "Fail (and stop the child) when it runs longer than `seconds` of wall-clock time (py_trees Timeout).",
        seconds=_seconds("seconds of wall-clock time"),
    ),
    _decorator(
        "delay",
        "Wait `seconds` of simulated time, then run the child (BT.CPP Delay).",
        seconds=_seconds("seconds of simulated time before the child starts"),
    ),
    _decorator("inverter", "Swap the child's SUCCESS and FAILURE."),
    _decorator("until_success", "Re-run the child until it succeeds (failure becomes RUNNING)."),
    _decorator("until_failure", "Re-run the child until it fails (success becomes RUNNING)."),
    _decorator("failure_is_success", "Report the child's FAILURE as SUCCESS."),
    _decorator("success_is_failure", "Report the child's SUCCESS as FAILURE."),
    _decorator("failure_is_running", "Report the child's FAILURE as RUNNING."),
    _decorator("success_is_running", "Report the child's SUCCESS as RUNNING."),
    _decorator("running_is_success", "Report the child's RUNNING as SUCCESS."),
    _decorator("running_is_failure", "Report the child's RUNNING as FAILURE."),
    _decorator("pass_through", "Report the child's status unchanged (a named grouping)."),
    _decorator(
        "one_shot",
        "Run the child to completion once; afterwards return that result without ticking it.",
        policy=NodeParam(
            Literal["on_completion", "on_success"],
            "on_completion",
            "on_completion: keep the first result; on_success: re-run after failures until one success",
        ),
    ),
    NodeType("always_success", "leaf", "Return SUCCESS (BT.CPP AlwaysSuccess)."),
    NodeType("always_failure", "leaf", "Return FAILURE (BT.CPP AlwaysFailure)."),
    NodeType("sleep", "leaf", "RUNNING for `seconds` of simulated time, then SUCCESS.", {"seconds": _SECONDS}),
    NodeType(
        "set_blackboard",
        "leaf",
        "Write a literal, or a copy of another entry, to an entry; SUCCESS (BT.CPP SetBlackboard).",
        {
            "key": NodeParam(Any, doc='the entry to write, as "{key}"', writes_entry=True),
            "value": NodeParam(Any, doc='a literal, or "{key}" to copy that entry', reads_entry=True),
        },
    ),
    NodeType(
        "condition",
        "leaf",
        "Check a blackboard entry: SUCCESS when the comparison holds, FAILURE otherwise or when it is missing.",
        {
            "key": NodeParam(str, doc='the entry to check, as "{key}"'),
            "equals": NodeParam(Any, None, "entry == value (a literal or a {key})"),
            "not_equals": NodeParam(Any, None, "entry != value (a literal or a {key})"),
            "less": NodeParam(Any, None, "entry < value (a literal or a {key})"),
            "less_equal": NodeParam(Any, None, "entry <= value (a literal or a {key})"),
            "greater": NodeParam(Any, None, "entry > value (a literal or a {key})"),
            "greater_equal": NodeParam(Any, None, "entry >= value (a literal or a {key})"),
            "exists": NodeParam(bool, None, "true: the entry has been written (the default check)"),
        },
    ),
    NodeType(
        "subtree",
        "subtree",
        "Include another tree file, with its own blackboard namespace and explicit remapping.",
        {
            "file": NodeParam(str, doc="path of the tree file, relative to this file"),
            "with": NodeParam(dict, {}, "the subtree's parameters: literals or {key} of this file (remapped)"),
        },
    ),
    NodeType(
        "for_each",
        "for_each",
        "Run the child once per item of a list, the item bound to `as` in the child's scope.",
        {
            "items": NodeParam(list, doc='the list, as "{key}" or a literal list'),
            "as": NodeParam(str, doc="name of the item's key inside the child"),
        },
    ),
]

BUILTIN_NODES: dict[str, NodeType] = {node.name: node for node in _NODES}
ALIASES: dict[str, str] = {"fallback": "selector"}
#: node types whose parameters the loader checks with code of their own
SPECIAL_PARAMS = ("condition", "subtree", "for_each")
CONDITION_OPERATORS = ("equals", "not_equals", "less", "less_equal", "greater", "greater_equal", "exists")


def canonical(type_name: str) -> NodeType | None:
    """The built-in node type a YAML key names (aliases resolved), or None for skills."""
    return BUILTIN_NODES.get(ALIASES.get(type_name, type_name))

"""A JSON Schema of tree files, generated from the built-in node types and the skill registry.

``rfgrasp schema > tree.schema.json`` lets an editor (VS Code's YAML extension, for one) complete node
types and port names and flag wrong literal types while the file is written. The loader remains
the authority: the schema cannot express references that nothing provides or include cycles.
"""

from __future__ import annotations

import types
import typing
from typing import Any

import numpy as np

from .registry import SkillRegistry
from .skill import REQUIRED, Skill
from .tree.nodes import ALIASES, BUILTIN_NODES, CONDITION_OPERATORS, NodeType
from .tree.typecheck import PARAMETER_TYPES

__all__ = ["tree_schema", "type_schema"]

_REF_PATTERN = r"^\{[A-Za-z_][A-Za-z0-9_]*\}$"
_REF = {"$ref": "#/$defs/ref"}
_NODE = {"$ref": "#/$defs/node"}


def type_schema(t: Any) -> dict[str, Any]:
    """The JSON Schema of a literal of Python type ``t`` (``{}`` when anything goes)."""
    if t is Any or t is object:
        return {}
    origin = typing.get_origin(t)
    args = typing.get_args(t)
    if origin in (typing.Union, types.UnionType):
        return {"anyOf": [type_schema(a) for a in args]}
    if origin is typing.Literal:
        return {"enum": list(args)}
    simple = {str: "string", int: "integer", float: "number", bool: "boolean", dict: "object", type(None): "null"}
    if t in simple:
        return {"type": simple[t]}
    if t is np.ndarray:
        return {"type": "array", "items": {"anyOf": [{"type": "number"}, {"type": "array"}]}}
    container = origin or t
    if container in (list, tuple, set, frozenset):
        schema: dict[str, Any] = {"type": "array"}
        if args and not (container is tuple and (len(args) > 1 and args[-1] is not Ellipsis)):
            schema["items"] = type_schema(args[0])
        return schema
    if container is dict:
        return {"type": "object"}
    return {"not": {}}  # no literal form: only a {key} will do


def _value(t: Any, ref_allowed: bool = True) -> dict[str, Any]:
    literal = type_schema(t)
    if not ref_allowed:
        return literal
    if literal == {"not": {}}:
        return _REF
    return {"anyOf": [_REF, literal]} if literal else {}


def _node_entry(type_name: str, body: dict[str, Any], doc: str, body_may_be_empty: bool) -> dict[str, Any]:
    value = {"anyOf": [{"type": "null"}, body]} if body_may_be_empty else body
    return {
        "type": "object",
        "description": doc,
        "properties": {type_name: value},
        "required": [type_name],
        "additionalProperties": False,
    }


def _builtin_body(node: NodeType) -> dict[str, Any]:
    properties: dict[str, Any] = {"name": {"type": "string", "description": "display name"}}
    required: list[str] = []
    for pname, param in node.params.items():
        schema: dict[str, Any]
        if node.name == "condition":
            schema = _REF if pname == "key" else ({"const": True} if pname == "exists" else {})
        elif node.name == "for_each" and pname == "items":
            schema = {"anyOf": [_REF, {"type": "array"}]}
        elif param.writes_entry:
            schema = _REF
        else:
            schema = _value(param.type, ref_allowed=param.parameter_ref or param.reads_entry)
        properties[pname] = {**schema, "description": param.doc}
        if param.required:
            required.append(pname)
    if node.children_key == "children":
        properties["children"] = {"type": "array", "items": _NODE, "minItems": 1}
        required.append("children")
    elif node.children_key == "child":
        properties["child"] = _NODE
        required.append("child")
    body: dict[str, Any] = {"type": "object", "properties": properties, "additionalProperties": False}
    if required:
        body["required"] = required
    if node.name == "condition":
        body["maxProperties"] = 3  # name, key and at most one of CONDITION_OPERATORS
        body["description"] = f"key plus at most one of {', '.join(CONDITION_OPERATORS)}"
    return body


def _skill_body(cls: type[Skill]) -> dict[str, Any]:
    properties: dict[str, Any] = {"name": {"type": "string", "description": "display name"}}
    required = []
    for pname, port in cls.PORTS.items():
        schema = _REF if port.direction == "output" else _value(port.type)
        text = f"{port.direction}: {port.doc}".rstrip(": ")
        entry = {**schema, "description": text}
        if port.direction == "input" and port.default is not REQUIRED and _json_plain(port.default):
            entry["default"] = port.default
        properties[pname] = entry
        if port.required or (port.direction == "output" and not port.key):
            required.append(pname)
    body: dict[str, Any] = {"type": "object", "properties": properties, "additionalProperties": False}
    if required:
        body["required"] = required
    return body


def tree_schema(registry: SkillRegistry) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a tree file, for the skills ``registry`` holds."""
    entries = []
    for node in BUILTIN_NODES.values():
        body = _builtin_body(node)
        names = [node.name, *(alias for alias, target in ALIASES.items() if target == node.name)]
        for type_name in names:
            entries.append(_node_entry(type_name, body, node.doc, "required" not in body))
    for name in registry.names():
        cls = registry.get(name)
        body = _skill_body(cls)
        doc = (cls.__doc__ or "").strip().splitlines()
        entries.append(_node_entry(name, body, doc[0] if doc else "", "required" not in body))
    parameter = {
        "type": "object",
        "properties": {
            "type": {"enum": list(PARAMETER_TYPES)},
            "default": {},
            "doc": {"type": "string"},
        },
        "additionalProperties": False,
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://rfgrasp-bt/tree.schema.json",
        "title": "rfgrasp-bt behaviour tree",
        "type": "object",
        "properties": {
            "tree": {"type": "string", "description": "the tree's name"},
            "description": {"type": "string"},
            "scenario": {"type": "string", "description": "default scenario file"},
            "parameters": {"type": "object", "additionalProperties": parameter},
            "outputs": {
                "type": "object",
                "additionalProperties": {
                    "type": "object",
                    "properties": {"type": {"enum": list(PARAMETER_TYPES)}, "doc": {"type": "string"}},
                    "additionalProperties": False,
                },
            },
            "root": _NODE,
        },
        "required": ["tree", "root"],
        "additionalProperties": False,
        "$defs": {
            "ref": {"type": "string", "pattern": _REF_PATTERN, "description": "a blackboard entry: {key}"},
            "node": {"anyOf": entries},
        },
    }


def _json_plain(value: Any) -> bool:
    if isinstance(value, str | int | float | bool) or value is None:
        return True
    if isinstance(value, list | tuple):
        return all(_json_plain(v) for v in value)
    return False

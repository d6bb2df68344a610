"""BehaviorTree.CPP v4 XML: export any tree (with a ``TreeNodesModel`` Groot2 reads), import such XML back.

Export writes ``<root BTCPP_format="4" main_tree_to_execute=...>`` with one ``<BehaviorTree ID=...>``
per tree file (the main tree and every included subtree) and a ``<TreeNodesModel>`` that declares
every registered skill (ports, types, defaults, descriptions), the tree language's own nodes that
BT.CPP does not have, and each tree as a ``<SubTree>`` whose ports are its parameters and outputs.

Node mapping. Native BT.CPP nodes where the semantics are the same: ``Sequence`` / ``ReactiveSequence``
(``memory: true`` / ``false``), ``Fallback`` / ``ReactiveFallback``, ``Parallel`` (thresholds),
``IfThenElse``, ``WhileDoElse``, ``SwitchN``, ``RetryUntilSuccessful`` (``retry``; ``num_attempts="-1"``
is ``until_success``), ``Repeat``, ``KeepRunningUntilFailure``, ``Inverter``, ``ForceSuccess``,
``ForceFailure``, ``AlwaysSuccess``, ``AlwaysFailure``, ``SetBlackboard``, ``SubTree``. The rest keep
their own IDs (``SimTimeout``, ``WallTimeout``, ``SimDelay``, ``SimSleep`` in seconds, ``CheckEntry``,
``ForEach``, ``PolicyParallel``, ``OneShot``, ...), declared in the model so Groot2 shows and edits
them. A subtree's file is kept in the ``_file`` attribute of its ``<SubTree>`` (BT.CPP skips
attributes that start with ``_``), its description and scenario in the model's ``MetadataFields``.

Import parses XML without a DTD (a ``<!DOCTYPE>`` or entity declaration is refused, so nothing is
expanded), at most :data:`MAX_XML_BYTES`, and reports problems at ``path:line:col``. YAML -> XML ->
YAML gives the same tree (:func:`tree_summary` is what the round-trip test compares).
"""

from __future__ import annotations

import json
import os
import typing
import xml.etree.ElementTree as ET  # noqa: S405 - only used to write XML; reading uses expat below
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.parsers import expat

import numpy as np
import yaml

from ..errors import InputError, Problem
from ..inputcheck import did_you_mean
from ..registry import SkillRegistry
from ..skill import REQUIRED, Skill
from ..yamlpos import load_text
from .nodes import BUILTIN_NODES, CONDITION_OPERATORS
from .spec import NodeSpec, ParameterSpec, Ref, TreeDocument, parse_ref
from .typecheck import PARAMETER_TYPES, describe_type

__all__ = ["MAX_XML_BYTES", "export_xml", "nodes_model_xml", "import_xml", "dump_tree", "tree_summary"]

MAX_XML_BYTES = 1 << 20

#: our kind -> (BT.CPP ID, {our parameter: XML attribute}); kinds decided by a parameter are special-cased
_SIMPLE: dict[str, tuple[str, dict[str, str]]] = {
    "if_then_else": ("IfThenElse", {}),
    "while_do_else": ("WhileDoElse", {}),
    "retry": ("RetryUntilSuccessful", {"attempts": "num_attempts"}),
    "repeat": ("Repeat", {"count": "num_cycles"}),
    "until_failure": ("KeepRunningUntilFailure", {}),
    "inverter": ("Inverter", {}),
    "failure_is_success": ("ForceSuccess", {}),
    "success_is_failure": ("ForceFailure", {}),
    "always_success": ("AlwaysSuccess", {}),
    "always_failure": ("AlwaysFailure", {}),
    "set_blackboard": ("SetBlackboard", {"key": "output_key", "value": "value"}),
    # the tree language's own nodes (declared in the TreeNodesModel)
    "timeout": ("SimTimeout", {"seconds": "seconds"}),
    "wall_timeout": ("WallTimeout", {"seconds": "seconds"}),
    "delay": ("SimDelay", {"seconds": "seconds"}),
    "sleep": ("SimSleep", {"seconds": "seconds"}),
    "for_each": ("ForEach", {"items": "items", "as": "as"}),
    "one_shot": ("OneShot", {"policy": "policy"}),
    "failure_is_running": ("FailureIsRunning", {}),
    "success_is_running": ("SuccessIsRunning", {}),
    "running_is_success": ("RunningIsSuccess", {}),
    "running_is_failure": ("RunningIsFailure", {}),
    "pass_through": ("PassThrough", {}),
}
#: the IDs BT.CPP itself registers (Groot2 knows them); every other ID is declared in the model
_NATIVE_IDS = {
    "Sequence",
    "ReactiveSequence",
    "Fallback",
    "ReactiveFallback",
    "Parallel",
    "IfThenElse",
    "WhileDoElse",
    "RetryUntilSuccessful",
    "Repeat",
    "KeepRunningUntilFailure",
    "Inverter",
    "ForceSuccess",
    "ForceFailure",
    "AlwaysSuccess",
    "AlwaysFailure",
    "SetBlackboard",
}
#: the XML IDs of our own nodes -> (model category, kind, {XML attribute: (type, description)})
_CUSTOM: dict[str, tuple[str, str, dict[str, tuple[str, str]]]] = {
    "PolicyParallel": (
        "Control",
        "parallel",
        {"policy": ("str", "success_on_all | success_on_one"), "synchronise": ("bool", "do not re-tick successes")},
    ),
    "CheckEntry": (
        "Condition",
        "condition",
        {
            "key": ("any", "the entry, {key}"),
            "operator": ("str", " | ".join(CONDITION_OPERATORS)),
            "value": ("any", "a literal or {key}"),
        },
    ),
}
for _kind, (_id, _attrs) in _SIMPLE.items():
    if _id not in _NATIVE_IDS:
        _node = BUILTIN_NODES[_kind]
        _category = "Control" if _node.kind == "composite" else "Decorator" if _node.children_key else "Action"
        _ports = {xml: (describe_type(_node.params[ours].type), _node.params[ours].doc) for ours, xml in _attrs.items()}
        _CUSTOM[_id] = (_category, _kind, _ports)
_BY_ID = {xml_id: kind for kind, (xml_id, _) in _SIMPLE.items()}
#: BT.CPP's explicit node form names the node in an ``ID`` attribute of its category's element.
_EXPLICIT = ("Action", "Condition", "Control", "Decorator")


# Values ---------------------------------------------------------------------------------------------


def _plain(value: Any) -> Any:
    """Plain lists, dicts and scalars (arrays, tuples and the loader's located containers become lists and dicts)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple | set | frozenset):
        return [_plain(v) for v in value]
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _encode(value: Any, declared: Any = Any) -> str:
    """An attribute's text: ``{key}``, a string as written, anything else as YAML flow (JSON)."""
    if isinstance(value, Ref):
        return str(value)
    if isinstance(value, str) and (declared is str or _reads_back(value)):
        return value
    return json.dumps(_plain(value))


def _reads_back(text: str) -> bool:
    try:
        return yaml.safe_load(text) == text
    except yaml.YAMLError:
        return False


def _decode(text: str, declared: Any, where: tuple[str, int, int]) -> Any:
    if parse_ref(text) is not None or declared is str:
        return text
    if typing.get_origin(declared) is typing.Literal and text in typing.get_args(declared):
        return text
    try:
        return _plain(load_text(text, where[0]))
    except InputError:
        raise InputError(Problem(*where, f"cannot read the value {text!r}")) from None


# Export ---------------------------------------------------------------------------------------------


@dataclass
class _Exporter:
    registry: SkillRegistry
    trees: dict[str, ET.Element] = field(default_factory=dict)
    models: dict[str, ET.Element] = field(default_factory=dict)
    ids: dict[Path, str] = field(default_factory=dict)

    def tree_id(self, document: TreeDocument) -> str:
        path = document.path.resolve()
        if path not in self.ids:
            base, index, taken = document.name, 2, set(self.ids.values())
            name = base
            while name in taken:
                name, index = f"{base}_{index}", index + 1
            self.ids[path] = name
            element = ET.Element("BehaviorTree", {"ID": name})
            self.trees[name] = element  # reserved before the body: include cycles cannot reach here
            element.append(self.node(document.root))
            self.models[name] = _subtree_model(name, document)
        return self.ids[path]

    def node(self, spec: NodeSpec) -> ET.Element:
        kind, p = spec.kind, spec.params
        attrs: dict[str, str] = {}
        if kind == "skill":
            assert spec.skill is not None
            xml_id = spec.type_name
            for port, value in p.items():
                attrs[port] = _encode(value, spec.skill.PORTS[port].type)
        elif kind == "subtree":
            assert spec.subtree is not None
            xml_id = "SubTree"
            attrs["ID"] = self.tree_id(spec.subtree)
            attrs["_file"] = p["file"]
            types = {**spec.subtree.parameters, **spec.subtree.outputs}
            for name, value in p["with"].items():
                attrs[name] = _encode(value, types[name].type)
        elif kind in ("sequence", "selector"):
            names = {"sequence": ("Sequence", "ReactiveSequence"), "selector": ("Fallback", "ReactiveFallback")}
            xml_id = names[kind][0 if p["memory"] else 1]
        elif kind == "parallel" and (p["success_threshold"] is not None or p["failure_threshold"] is not None):
            xml_id = "Parallel"
            for ours, xml in (("success_threshold", "success_count"), ("failure_threshold", "failure_count")):
                if p[ours] is not None:
                    attrs[xml] = _encode(p[ours], int)
        elif kind == "parallel":
            xml_id = "PolicyParallel"
            attrs = {"policy": p["policy"], "synchronise": _encode(p["synchronise"], bool)}
        elif kind == "switch":
            xml_id = f"Switch{len(p['cases'])}"
            attrs["variable"] = _encode(p["key"])
            for index, case in enumerate(p["cases"], start=1):
                attrs[f"case_{index}"] = _encode(case)
        elif kind == "condition":
            xml_id = "CheckEntry"
            attrs["key"] = _encode(p["key"])
            if p["operator"] != "exists":
                attrs["operator"] = p["operator"]
                attrs["value"] = _encode(p["value"])
        elif kind == "until_success":
            xml_id, attrs = "RetryUntilSuccessful", {"num_attempts": "-1"}
        else:
            xml_id, mapping = _SIMPLE[kind]
            declared = BUILTIN_NODES[kind].params
            attrs = {xml: _encode(p[ours], declared[ours].type) for ours, xml in mapping.items()}
        default_name = spec.subtree.name if spec.subtree else spec.type_name if kind == "skill" else kind
        if spec.name != default_name:
            attrs = {"name": spec.name, **attrs}
        element = ET.Element(xml_id, attrs)
        for child in spec.children:
            element.append(self.node(child))
        return element


def _port(direction: str, name: str, type_name: str, doc: str, default: Any = REQUIRED) -> ET.Element:
    attrs = {"name": name, "type": type_name}
    if default is not REQUIRED and default is not None:
        attrs["default"] = _encode(default, str if type_name == "str" else Any)
    element = ET.Element(f"{direction}_port", attrs)
    element.text = doc or None
    return element


def _metadata(parent: ET.Element, **fields: str | None) -> None:
    present = {k: v for k, v in fields.items() if v}
    if present:
        root = ET.SubElement(parent, "MetadataFields")
        for key, value in present.items():
            ET.SubElement(root, "Metadata", {key: value})


def _subtree_model(tree_id: str, document: TreeDocument) -> ET.Element:
    element = ET.Element("SubTree", {"ID": tree_id})
    for spec in document.parameters.values():
        element.append(_port("input", spec.name, spec.type_name, spec.doc, spec.default))
    for spec in document.outputs.values():
        element.append(_port("output", spec.name, spec.type_name, spec.doc))
    _metadata(element, description=document.description, scenario=document.scenario)
    return element


def _skill_model(cls: type[Skill]) -> ET.Element:
    element = ET.Element("Condition" if cls.CONDITION else "Action", {"ID": cls.NAME})
    for name, port in cls.PORTS.items():
        default = Ref(port.key) if port.key else port.default  # BT.CPP's default remapping
        element.append(_port(port.direction, name, describe_type(port.type), port.doc, default))
    doc = (cls.__doc__ or "").strip()
    _metadata(element, description=" ".join(doc.split()))
    return element


def _model(registry: SkillRegistry, extra: dict[str, ET.Element] | None = None) -> ET.Element:
    model = ET.Element("TreeNodesModel")
    for name in registry:
        model.append(_skill_model(registry.get(name)))
    for xml_id, (category, kind, ports) in _CUSTOM.items():
        element = ET.SubElement(model, category, {"ID": xml_id})
        for name, (type_name, doc) in ports.items():
            element.append(_port("input", name, type_name, doc))
        _metadata(element, description=BUILTIN_NODES[kind].doc)
    for element in (extra or {}).values():
        model.append(element)
    return model


def _text(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def export_xml(document: TreeDocument, registry: SkillRegistry) -> str:
    """The tree and every subtree it includes as one BT.CPP v4 XML document, with its TreeNodesModel."""
    exporter = _Exporter(registry)
    main = exporter.tree_id(document)
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": main})
    root.extend(exporter.trees.values())
    root.append(_model(registry, exporter.models))
    return _text(root)


def nodes_model_xml(registry: SkillRegistry) -> str:
    """A BT.CPP v4 file holding only the TreeNodesModel (every registered skill and our own nodes): Groot2's palette."""
    root = ET.Element("root", {"BTCPP_format": "4"})
    root.append(_model(registry))
    return _text(root)


# Import ---------------------------------------------------------------------------------------------


@dataclass
class _Element:
    tag: str
    attrs: dict[str, str]
    line: int
    col: int
    children: list[_Element] = field(default_factory=list)
    text: str = ""

    def first(self, tag: str) -> _Element | None:
        return next((c for c in self.children if c.tag == tag), None)


def _parse(text: str, path: str) -> _Element:
    if len(text.encode("utf-8")) > MAX_XML_BYTES:
        raise InputError(Problem(path, 1, 1, f"file is larger than {MAX_XML_BYTES} bytes"))
    parser = expat.ParserCreate()
    stack: list[_Element] = []
    roots: list[_Element] = []

    def refuse(*_: Any) -> None:
        raise InputError(
            Problem(path, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1, "XML with a DTD is not accepted")
        )

    def start(tag: str, attrs: dict[str, str]) -> None:
        element = _Element(tag, attrs, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)
        (stack[-1].children if stack else roots).append(element)
        stack.append(element)

    def end(_: str) -> None:
        stack.pop()

    def data(chunk: str) -> None:
        if stack:
            stack[-1].text += chunk

    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = data
    try:
        parser.Parse(text, True)
    except expat.ExpatError as exc:
        raise InputError(
            Problem(path, exc.lineno, exc.offset + 1, f"XML syntax: {expat.ErrorString(exc.code)}")
        ) from None
    return roots[0]


@dataclass
class _Importer:
    path: str
    registry: SkillRegistry
    models: dict[str, _Element]
    problems: list[Problem] = field(default_factory=list)

    def problem(self, element: _Element, message: str) -> None:
        self.problems.append(Problem(self.path, element.line, element.col, message))

    def value(self, element: _Element, text: str, declared: Any) -> Any:
        try:
            return _decode(text, declared, (self.path, element.line, element.col))
        except InputError as exc:
            self.problems.extend(exc.problems)
            return text

    def node(self, element: _Element) -> dict[str, Any] | None:
        attrs = dict(element.attrs)
        name = attrs.pop("name", None)
        tag = element.tag
        if tag in _EXPLICIT and "ID" in attrs:  # BT.CPP's explicit form: <Action ID="locate_rfid" .../>
            tag = attrs.pop("ID")
        body: dict[str, Any] = {}
        if tag in self.registry:
            kind = tag
            ports = self.registry.get(tag).PORTS
            for key, text in attrs.items():
                body[key] = self.value(element, text, ports[key].type if key in ports else Any)
        elif tag == "SubTree":
            kind = "subtree"
            tree_id, file = attrs.pop("ID", None), attrs.pop("_file", None)
            if file is None:
                file = f"{tree_id}.yaml"
            types = {
                port.attrs.get("name"): PARAMETER_TYPES.get(port.attrs.get("type", "any"), Any)
                for port in (self.models[tree_id].children if tree_id in self.models else [])
            }
            body = {"file": file}
            if attrs:
                body["with"] = {k: self.value(element, v, types.get(k, Any)) for k, v in attrs.items()}
        elif tag in ("Sequence", "ReactiveSequence", "Fallback", "ReactiveFallback"):
            kind = "sequence" if "Sequence" in tag else "selector"
            body = {"memory": not tag.startswith("Reactive")}
        elif tag == "Parallel":
            kind = "parallel"
            for xml, ours in (("success_count", "success_threshold"), ("failure_count", "failure_threshold")):
                if xml in attrs:
                    body[ours] = self.value(element, attrs[xml], int)
        elif tag == "PolicyParallel":
            kind = "parallel"
            body = {"policy": attrs.get("policy", "success_on_all")}
            body["synchronise"] = self.value(element, attrs.get("synchronise", "true"), bool)
        elif tag.startswith("Switch") and tag[6:].isdigit():
            kind = "switch"
            body = {"key": attrs.get("variable", ""), "cases": []}
            for index in range(1, int(tag[6:]) + 1):
                body["cases"].append(self.value(element, attrs.get(f"case_{index}", ""), Any))
        elif tag == "CheckEntry":
            kind = "condition"
            body = {"key": attrs.get("key", "")}
            if "operator" in attrs:
                body[attrs["operator"]] = self.value(element, attrs.get("value", ""), Any)
        elif tag == "RetryUntilSuccessful" and attrs.get("num_attempts") == "-1":
            kind = "until_success"
        elif tag in _BY_ID:
            kind = _BY_ID[tag]
            node_type = BUILTIN_NODES[kind]
            mapping = {xml: ours for ours, xml in _SIMPLE[kind][1].items()}
            for key, text in attrs.items():
                ours = mapping.get(key, key)
                declared = node_type.params[ours].type if ours in node_type.params else Any
                body[ours] = self.value(element, text, declared)
        else:
            builtin = sorted({*_BY_ID, *_NATIVE_IDS, "SubTree", "CheckEntry", "PolicyParallel", "SwitchN"})
            hint = did_you_mean(tag, [*builtin, *self.registry.names()], show=str)
            self.problem(
                element, f"unknown node <{tag}>{hint} (not a registered skill nor one of {', '.join(builtin)})"
            )
            return None
        if name is not None:
            body = {"name": name, **body}
        children = [child for child in (self.node(c) for c in element.children if c.tag != "MetadataFields") if child]
        builtin_type = BUILTIN_NODES.get(kind)
        if builtin_type is not None and builtin_type.children_key == "children":
            body["children"] = children
        elif builtin_type is not None and builtin_type.children_key == "child":
            if len(children) != 1:
                self.problem(element, f"<{tag}> takes exactly one child, got {len(children)}")
            elif children:
                body["child"] = children[0]
        elif children:
            self.problem(element, f"<{tag}> takes no children")
        return {kind: body}

    def document(self, tree: _Element) -> dict[str, Any]:
        tree_id = tree.attrs.get("ID", "")
        data: dict[str, Any] = {"tree": tree_id}
        model = self.models.get(tree_id)
        parameters: dict[str, Any] = {}
        outputs: dict[str, Any] = {}
        if model is not None:
            metadata = model.first("MetadataFields")
            for field_element in metadata.children if metadata else []:
                for key in ("description", "scenario"):
                    if key in field_element.attrs:
                        data[key] = field_element.attrs[key]
            for port in model.children:
                if port.tag not in ("input_port", "output_port"):
                    continue
                type_name = port.attrs.get("type", "any")
                entry: dict[str, Any] = {"type": type_name}
                if "default" in port.attrs:
                    entry["default"] = self.value(port, port.attrs["default"], PARAMETER_TYPES.get(type_name, Any))
                if port.text.strip():
                    entry["doc"] = port.text.strip()
                (parameters if port.tag == "input_port" else outputs)[port.attrs.get("name", "")] = entry
        if parameters:
            data["parameters"] = parameters
        if outputs:
            data["outputs"] = outputs
        if len(tree.children) != 1:
            self.problem(tree, f'<BehaviorTree ID="{tree_id}"> holds one root node, got {len(tree.children)}')
        else:
            data["root"] = self.node(tree.children[0])
        return data


def import_xml(text: str, path: str, registry: SkillRegistry) -> dict[str, dict[str, Any]]:
    """Tree files (relative path -> YAML data) from BT.CPP v4 XML: the main tree first, as ``<main ID>.yaml``.

    Each subtree goes to the file its ``<SubTree _file=...>`` names (relative to the including tree's
    file, as ``subtree: {file: ...}`` is), else ``<ID>.yaml``. Trees no ``<SubTree>`` reaches are left out.
    """
    root = _parse(text, path)
    if root.tag != "root" or root.attrs.get("BTCPP_format") != "4":
        raise InputError(Problem(path, root.line, root.col, 'expected <root BTCPP_format="4">'))
    model_root = root.first("TreeNodesModel")
    models = {m.attrs.get("ID", ""): m for m in (model_root.children if model_root else []) if m.tag == "SubTree"}
    trees = [c for c in root.children if c.tag == "BehaviorTree"]
    if not trees:
        raise InputError(Problem(path, root.line, root.col, "no <BehaviorTree> in the file"))
    main_id = root.attrs.get("main_tree_to_execute", trees[0].attrs.get("ID", "main"))
    by_id = {tree.attrs.get("ID", ""): tree for tree in trees}
    if main_id not in by_id:
        raise InputError(
            Problem(path, root.line, root.col, f'main_tree_to_execute names no <BehaviorTree ID="{main_id}">')
        )
    importer = _Importer(path, registry, models)
    files = {main_id: Path(f"{main_id}.yaml")}  # each tree's file, relative to the main tree's folder

    def place(element: _Element, folder: Path) -> None:
        tree_id = element.attrs.get("ID")
        if element.tag == "SubTree" and tree_id in by_id and tree_id not in files:
            files[tree_id] = Path(os.path.normpath(folder / element.attrs.get("_file", f"{tree_id}.yaml")))
            place(by_id[tree_id], files[tree_id].parent)
        for child in element.children:
            place(child, folder)

    place(by_id[main_id], Path("."))
    result: dict[str, dict[str, Any]] = {}
    for tree_id, file in files.items():
        result[file.as_posix()] = importer.document(by_id[tree_id])
    if importer.problems:
        raise InputError(importer.problems)
    return result


def dump_tree(data: dict[str, Any]) -> str:
    """One imported tree as YAML text (keys in the order the tree language documents them)."""
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=120)


# Round trips ----------------------------------------------------------------------------------------


def tree_summary(document: TreeDocument) -> dict[str, Any]:
    """What makes two tree documents the same tree: names, parameters, outputs, and every node's kind,
    name, parameters and children (subtrees included), with aliases resolved and values made plain."""

    def parameter(spec: ParameterSpec) -> tuple[Any, ...]:
        return (spec.type_name, None if spec.default is REQUIRED else _plain(spec.default), spec.doc)

    def node(spec: NodeSpec) -> dict[str, Any]:
        params = {k: str(v) if isinstance(v, Ref) else _plain(v) for k, v in spec.params.items()}
        if spec.kind == "subtree":
            params["with"] = {k: str(v) if isinstance(v, Ref) else _plain(v) for k, v in spec.params["with"].items()}
        data = {"kind": spec.kind, "name": spec.name, "params": params, "children": [node(c) for c in spec.children]}
        if spec.subtree is not None:
            data["subtree"] = tree_summary(spec.subtree)
        return data

    return {
        "tree": document.name,
        "description": document.description,
        "scenario": document.scenario,
        "parameters": {k: parameter(v) for k, v in document.parameters.items()},
        "outputs": {k: parameter(v) for k, v in document.outputs.items()},
        "root": node(document.root),
    }

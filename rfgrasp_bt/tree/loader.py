"""Load and validate tree files, reporting every problem at once as ``path:line:col: message``.

Loading parses YAML safely (:mod:`rfgrasp_bt.yamlpos`) and checks the file against the node
types (:mod:`.nodes`) and the skill registry; it never imports or evaluates anything the file
names. Checks: YAML syntax, the file's layout, unknown node types (with the closest valid names),
unknown or missing parameters and ports, literal types against declared types, ``{key}``
references that nothing provides (not a parameter, not written by any output port or subtree in the
same file, not an enclosing ``for_each`` variable), and include cycles.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import registry as _registry
from ..errors import InputError, Problem
from ..inputcheck import did_you_mean, unknown_key_message
from ..skill import REQUIRED, Skill
from ..yamlpos import LocatedDict, LocatedList, load, location_of
from .nodes import ALIASES, BUILTIN_NODES, CONDITION_OPERATORS, SPECIAL_PARAMS, NodeType, canonical
from .spec import NodeSpec, ParameterSpec, Ref, Source, TreeDocument, looks_like_ref, parse_ref
from .typecheck import PARAMETER_TYPES, coerce_literal, compatible, describe_type, literal_problem

__all__ = ["load_tree", "validate_tree"]

_TOP_LEVEL = ("tree", "description", "scenario", "parameters", "outputs", "root")
_PARAMETER_KEYS = ("type", "default", "doc")


def load_tree(path: str | Path, registry: _registry.SkillRegistry | None = None) -> TreeDocument:
    """Load a tree file and everything it includes; raise :class:`InputError` listing every problem."""
    loader = _Loader(registry if registry is not None else _registry.default_registry())
    document = loader.load_file(Path(path), include_site=None)
    if loader.problems or document is None:
        raise InputError(loader.problems)
    return document


def validate_tree(path: str | Path, registry: _registry.SkillRegistry | None = None) -> list[Problem]:
    """Every problem of a tree file (empty when it is valid)."""
    try:
        load_tree(path, registry)
    except InputError as exc:
        return exc.problems
    return []


@dataclass
class _Read:
    ref: Ref
    source: Source
    expected: Any
    loop_vars: frozenset[str]
    what: str


@dataclass
class _FileScope:
    """What one file's nodes read and write, checked once the whole file has been parsed."""

    path: str
    parameters: dict[str, ParameterSpec]
    reads: list[_Read] = field(default_factory=list)
    parameter_reads: list[_Read] = field(default_factory=list)
    writes: dict[str, tuple[Any, Source]] = field(default_factory=dict)


class _Loader:
    def __init__(self, registry: _registry.SkillRegistry) -> None:
        self.registry = registry
        self.problems: list[Problem] = []
        self.cache: dict[Path, TreeDocument | None] = {}
        self.stack: list[Path] = []

    # Problems -----------------------------------------------------------------------------------

    def problem(self, source: Source, message: str) -> None:
        self.problems.append(Problem(source.path, source.line, source.col, message))

    @staticmethod
    def at(path: str, container: Any, key: Any) -> Source:
        line, col = location_of(container, key)
        return Source(path, line, col)

    @staticmethod
    def at_key(path: str, container: Any, key: Any) -> Source:
        if isinstance(container, LocatedDict):
            line, col = container.where_key(key)
            return Source(path, line, col)
        return _Loader.at(path, container, key)

    @staticmethod
    def loc(path: str, value: Any) -> Source:
        line, col = getattr(value, "loc", (1, 1))
        return Source(path, line, col)

    def unknown_keys(self, path: str, mapping: LocatedDict, allowed: list[str], what: str) -> None:
        for key in mapping:
            if key not in allowed:
                comma = '; inside {...} a comma ends a value: quote a value that holds one (doc: "a, b in order")'
                message = unknown_key_message(what, key, allowed, comma if mapping[key] is None else "")
                self.problem(self.at_key(path, mapping, key), message)

    # Files --------------------------------------------------------------------------------------

    def load_file(self, path: Path, include_site: Source | None) -> TreeDocument | None:
        resolved = path.resolve()
        if resolved in self.stack:
            cycle = " -> ".join(p.name for p in [*self.stack[self.stack.index(resolved) :], resolved])
            assert include_site is not None
            self.problem(include_site, f"include cycle: {cycle}")
            return None
        if resolved in self.cache:
            return self.cache[resolved]
        shown = str(path)
        try:
            data = load(path)
        except InputError as exc:
            if include_site is not None and exc.problems[0].message.startswith("cannot read file"):
                self.problem(include_site, f"subtree file '{shown}' not found")
            else:
                self.problems.extend(exc.problems)
            self.cache[resolved] = None
            return None
        self.stack.append(resolved)
        try:
            document = self.document(shown, path, data)
        finally:
            self.stack.pop()
        self.cache[resolved] = document
        return document

    def document(self, shown: str, path: Path, data: Any) -> TreeDocument | None:
        if not isinstance(data, LocatedDict):
            self.problem(Source(shown, 1, 1), "a tree file is a mapping with keys tree, description, parameters, root")
            return None
        self.unknown_keys(shown, data, list(_TOP_LEVEL), "a tree file")
        top = Source(shown, *data.loc)
        name = data.get("tree")
        if not isinstance(name, str) or not name:
            where = self.at(shown, data, "tree") if "tree" in data else top
            self.problem(where, "'tree:' must name the tree (a non-empty string)")
            name = path.stem
        description = data.get("description", "")
        if isinstance(description, str):
            description = " ".join(description.split())  # folded YAML blocks end in a newline
        else:
            self.problem(self.at(shown, data, "description"), "'description:' must be a string")
            description = ""
        scenario = data.get("scenario")
        if scenario is not None and not isinstance(scenario, str):
            self.problem(self.at(shown, data, "scenario"), "'scenario:' must be a path (a string)")
            scenario = None
        parameters = self.parameters(shown, data)
        outputs = self.parameters(shown, data, "outputs")
        for oname in set(outputs) & set(parameters):
            self.problem(self.at_key(shown, data["outputs"], oname), f"'{oname}' is both a parameter and an output")
        scope = _FileScope(shown, {**parameters, **outputs})
        if "root" not in data:
            self.problem(top, "the tree file has no 'root:' node")
            return None
        root = self.node(shown, path, data, "root", scope, frozenset())
        self.check_references(scope)
        for oname, output in outputs.items():
            if oname not in scope.writes and output.source is not None:
                self.problem(output.source, f"output '{oname}' is declared but no node of the tree writes it")
        if root is None:
            return None
        written = {key for key in scope.writes if key in parameters}
        scenario_source = self.at(shown, data, "scenario") if scenario is not None else None
        document = TreeDocument(path, name, description, scenario, parameters, root, written, scenario_source)
        document.outputs = outputs
        return document

    def parameters(self, path: str, data: LocatedDict, section: str = "parameters") -> dict[str, ParameterSpec]:
        """The ``parameters:`` (or ``outputs:``, which take no default) of a file."""
        raw = data.get(section)
        if raw is None:
            return {}
        keys = list(_PARAMETER_KEYS) if section == "parameters" else ["type", "doc"]
        if not isinstance(raw, LocatedDict):
            self.problem(self.at(path, data, section), f"'{section}:' must map names to {{{', '.join(keys)}}}")
            return {}
        result: dict[str, ParameterSpec] = {}
        for pname, body in raw.items():
            key_source = self.at_key(path, raw, pname)
            if not isinstance(pname, str) or not pname.isidentifier():
                self.problem(key_source, f"parameter name {pname!r} must be an identifier")
                continue
            if not isinstance(body, LocatedDict):
                self.problem(self.at(path, raw, pname), f"parameter '{pname}' must be a mapping {{type, default, doc}}")
                continue
            self.unknown_keys(
                path, body, keys, f"parameter '{pname}'" if section == "parameters" else f"output '{pname}'"
            )
            type_name = body.get("type", "any")
            if type_name not in PARAMETER_TYPES:
                hint = did_you_mean(str(type_name), list(PARAMETER_TYPES))
                message = f"parameter '{pname}': unknown type {type_name!r}{hint} (types: {', '.join(PARAMETER_TYPES)})"
                self.problem(self.at(path, body, "type"), message)
                continue
            ptype = PARAMETER_TYPES[type_name]
            default = body.get("default", REQUIRED)
            if default is not REQUIRED:
                if parse_ref(default) is not None:
                    self.problem(self.at(path, body, "default"), f"parameter '{pname}': a default must be a literal")
                    continue
                issue = literal_problem(default, ptype)
                if issue is not None:
                    self.problem(self.at(path, body, "default"), f"parameter '{pname}' default: {issue}")
                    continue
                default = coerce_literal(default, ptype)
            doc = body.get("doc", "")
            if not isinstance(doc, str):
                self.problem(self.at(path, body, "doc"), f"parameter '{pname}': 'doc' must be a string")
                doc = str(doc)
            result[pname] = ParameterSpec(pname, ptype, str(type_name), default, doc, key_source)
        return result

    # Nodes --------------------------------------------------------------------------------------

    def node(
        self, path: str, file: Path, container: Any, key: Any, scope: _FileScope, loop_vars: frozenset[str]
    ) -> NodeSpec | None:
        value = container[key]
        where = self.at(path, container, key)
        if isinstance(value, str) and value:
            self.problem(where, f"a node is a one-key mapping; write '{value}: {{...}}' (or '{value}: {{}}')")
            return None
        if not isinstance(value, LocatedDict) or len(value) != 1:
            found = f"found keys {', '.join(map(str, value))}" if isinstance(value, dict) else f"found {value!r}"
            self.problem(where, f"a node is a mapping with exactly one key, its type ({found}); check the indentation")
            return None
        type_name = next(iter(value))
        type_source = self.at_key(path, value, type_name)
        body = value[type_name]
        if body is None:
            body = LocatedDict()
            body.loc, body.key_loc, body.value_loc = (type_source.line, type_source.col), {}, {}
        if not isinstance(body, LocatedDict):
            self.problem(self.at(path, value, type_name), f"'{type_name}' takes a mapping of its parameters")
            return None
        name = body.get("name", type_name)
        if not isinstance(name, str) or not name:
            self.problem(self.at(path, body, "name"), "'name' must be a non-empty string")
            name = str(type_name)
        node_type = canonical(str(type_name))
        if node_type is not None:
            return self.builtin(path, file, node_type, str(type_name), name, body, type_source, scope, loop_vars)
        if isinstance(type_name, str) and type_name in self.registry:
            return self.skill(path, type_name, name, body, type_source, scope, loop_vars)
        known = [*BUILTIN_NODES, *ALIASES, *self.registry.names()]
        self.problem(type_source, f"unknown node type '{type_name}'{did_you_mean(str(type_name), known)}")
        return None

    def builtin(
        self,
        path: str,
        file: Path,
        node_type: NodeType,
        written_type: str,
        name: str,
        body: LocatedDict,
        type_source: Source,
        scope: _FileScope,
        loop_vars: frozenset[str],
    ) -> NodeSpec | None:
        children_key = node_type.children_key
        allowed = [*node_type.params, "name", *([children_key] if children_key else [])]
        self.unknown_keys(path, body, allowed, f"'{written_type}'")
        params: dict[str, Any] = {}
        for pname, param in node_type.params.items():
            if pname not in body:
                if param.required:
                    doc = f" ({param.doc})" if param.doc else ""
                    self.problem(type_source, f"'{written_type}' needs '{pname}'{doc}")
                else:
                    params[pname] = param.default
                continue
            raw = body[pname]
            source = self.at(path, body, pname)
            if node_type.name in SPECIAL_PARAMS:
                params[pname] = raw  # checked by the kind-specific code below
                continue
            ref = parse_ref(raw)
            if param.writes_entry:
                if ref is None:
                    message = f"'{written_type}.{pname}' is written: bind it to a {{key}}, got {raw!r}"
                    self.problem(source, message + _quote_hint(raw))
                    continue
                scope.writes.setdefault(ref.key, (Any, source))
                params[pname] = ref
                continue
            if ref is not None and param.reads_entry:
                scope.reads.append(_Read(ref, source, param.type, loop_vars, f"'{written_type}.{pname}'"))
                params[pname] = ref
                continue
            if ref is not None and param.parameter_ref:
                scope.parameter_reads.append(_Read(ref, source, param.type, loop_vars, f"'{written_type}.{pname}'"))
                params[pname] = ref
                continue
            issue = "a {key} is not allowed here" if ref is not None else literal_problem(raw, param.type)
            if issue is not None:
                self.problem(source, f"'{written_type}.{pname}': {issue}")
                continue
            params[pname] = coerce_literal(raw, param.type)
        spec = NodeSpec(written_type, node_type.name, name, params, source=type_source)
        if node_type.name == "condition":
            self.condition(path, body, spec, scope, loop_vars)
        elif node_type.name == "subtree":
            self.subtree(path, file, body, spec, scope, loop_vars)
            return spec
        elif node_type.name == "for_each":
            loop_vars = self.for_each(path, body, spec, scope, loop_vars)
        self.literal_ranges(path, body, spec, node_type)
        if children_key == "children":
            children = body.get("children")
            if not isinstance(children, LocatedList) or not children:
                self.problem(type_source, f"'{written_type}' needs 'children:', a list of nodes")
            else:
                for index in range(len(children)):
                    child = self.node(path, file, children, index, scope, loop_vars)
                    if child is not None:
                        spec.children.append(child)
            if node_type.arity is not None and not node_type.arity[1](len(spec.children), spec.params):
                self.problem(type_source, f"'{written_type}' takes {node_type.arity[0]}, got {len(spec.children)}")
        elif children_key == "child":
            if "child" not in body:
                self.problem(type_source, f"'{written_type}' needs 'child:', one node")
            else:
                child = self.node(path, file, body, "child", scope, loop_vars)
                if child is not None:
                    spec.children.append(child)
        return spec

    def literal_ranges(self, path: str, body: LocatedDict, spec: NodeSpec, node_type: NodeType) -> None:
        for pname, param in node_type.params.items():
            value = spec.params.get(pname)
            if pname in body and not isinstance(value, Ref):
                issue = param.range_problem(f"'{spec.type_name}.{pname}'", value)
                if issue is not None:
                    self.problem(self.at(path, body, pname), issue)

    def condition(
        self, path: str, body: LocatedDict, spec: NodeSpec, scope: _FileScope, loop_vars: frozenset[str]
    ) -> None:
        key_value = body.get("key")
        ref = parse_ref(key_value)
        if "key" in body and ref is None:
            self.problem(
                self.at(path, body, "key"),
                f"'condition.key' must be a {{key}}, got {key_value!r}{_quote_hint(key_value)}",
            )
        elif ref is not None:
            scope.reads.append(_Read(ref, self.at(path, body, "key"), Any, loop_vars, "'condition.key'"))
        spec.params["key"] = ref
        operators = [op for op in CONDITION_OPERATORS if op in body]
        if len(operators) > 1:
            self.problem(spec.source or Source(path, 1, 1), f"'condition' takes one comparison, got {operators}")
        if "exists" in body and body["exists"] is not True:
            self.problem(self.at(path, body, "exists"), "'condition.exists' can only be true")
        spec.params = {"key": ref, "operator": operators[0] if operators else "exists"}
        if operators and operators[0] != "exists":
            operand = body[operators[0]]
            operand_ref = parse_ref(operand)
            if operand_ref is not None:
                source = self.at(path, body, operators[0])
                scope.reads.append(_Read(operand_ref, source, Any, loop_vars, f"'condition.{operators[0]}'"))
            spec.params["value"] = operand_ref if operand_ref is not None else operand

    def for_each(
        self, path: str, body: LocatedDict, spec: NodeSpec, scope: _FileScope, loop_vars: frozenset[str]
    ) -> frozenset[str]:
        items = body.get("items")
        ref = parse_ref(items)
        if ref is not None:
            scope.reads.append(_Read(ref, self.at(path, body, "items"), list, loop_vars, "'for_each.items'"))
            spec.params["items"] = ref
        elif "items" in body and not isinstance(items, list):
            self.problem(
                self.at(path, body, "items"),
                f"'for_each.items' must be a {{key}} or a list, got {items!r}{_quote_hint(items)}",
            )
        elif isinstance(items, list) and any(item is None for item in items):
            self.problem(self.at(path, body, "items"), "'for_each.items' cannot hold null items")
        variable = body.get("as")
        if "as" not in body:
            return loop_vars
        source = self.at(path, body, "as")
        if not isinstance(variable, str) or not variable.isidentifier():
            self.problem(source, f"'for_each.as' must be a key name (an identifier), got {variable!r}")
            return loop_vars
        if variable in loop_vars or variable in scope.parameters:
            what = "an enclosing for_each variable" if variable in loop_vars else "a tree parameter"
            self.problem(source, f"'for_each.as: {variable}' shadows {what}; pick another name")
        return loop_vars | {variable}

    def subtree(
        self, path: str, file: Path, body: LocatedDict, spec: NodeSpec, scope: _FileScope, loop_vars: frozenset[str]
    ) -> None:
        target = body.get("file")
        if "file" not in body:
            return
        file_source = self.at(path, body, "file")
        if not isinstance(target, str) or not target:
            self.problem(file_source, f"'subtree.file' must be a path, got {target!r}")
            return
        child_path = Path(os.path.normpath(file.parent / target))
        child = self.load_file(child_path, include_site=file_source)
        bindings = body.get("with", {})
        if bindings is None:
            bindings = {}
        if not isinstance(bindings, dict):
            self.problem(self.at(path, body, "with"), "'subtree.with' maps the subtree's parameters to values")
            return
        if child is None:
            return
        spec.subtree = child
        if "name" not in body:
            spec.name = child.name
        spec.params = {"file": target, "with": {}}
        for pname, value in bindings.items():
            source = self.at(path, bindings, pname)
            if pname in child.outputs:
                output_ref = parse_ref(value)
                if output_ref is None:
                    message = f"subtree output '{pname}' is written: bind it to a {{key}}, got {value!r}"
                    self.problem(source, message + _quote_hint(value))
                    continue
                scope.writes.setdefault(output_ref.key, (child.outputs[pname].type, source))
                spec.params["with"][pname] = output_ref
                continue
            parameter = child.parameters.get(pname)
            if parameter is None:
                names = [*child.parameters, *child.outputs]
                self.problem(
                    self.at_key(path, bindings, pname),
                    f"subtree '{child.name}' has no parameter '{pname}'{did_you_mean(str(pname), names)}"
                    f" (parameters: {', '.join(names) or 'none'})",
                )
                continue
            ref = parse_ref(value)
            if ref is not None:
                if pname in child.written_parameters:
                    scope.writes.setdefault(ref.key, (parameter.type, source))
                else:
                    what = f"subtree parameter '{pname}'"
                    scope.reads.append(_Read(ref, source, parameter.type, loop_vars, what))
                spec.params["with"][pname] = ref
                continue
            issue = "not a valid {key}" if looks_like_ref(value) else literal_problem(value, parameter.type)
            if issue is not None:
                self.problem(source, f"subtree parameter '{pname}': {issue}{_quote_hint(value)}")
                continue
            spec.params["with"][pname] = coerce_literal(value, parameter.type)
        for pname, parameter in child.parameters.items():
            if parameter.required and pname not in bindings:
                doc = f" ({parameter.doc})" if parameter.doc else ""
                self.problem(spec.source or file_source, f"subtree '{child.name}' needs parameter '{pname}'{doc}")

    def skill(
        self,
        path: str,
        type_name: str,
        name: str,
        body: LocatedDict,
        type_source: Source,
        scope: _FileScope,
        loop_vars: frozenset[str],
    ) -> NodeSpec:
        cls: type[Skill] = self.registry.get(type_name)
        ports = cls.PORTS
        for key in body:
            if key != "name" and key not in ports:
                names = list(ports)
                self.problem(
                    self.at_key(path, body, key),
                    f"skill '{type_name}' has no port '{key}'{did_you_mean(str(key), names)}"
                    f" (ports: {', '.join(names) or 'none'})",
                )
        params: dict[str, Any] = {}
        for pname, port in ports.items():
            if pname not in body and port.key:
                default = Ref(port.key)
                what = f"port '{type_name}.{pname}', unbound"
                if port.direction == "output":
                    scope.writes.setdefault(default.key, (port.type, type_source))
                else:
                    scope.reads.append(_Read(default, type_source, port.type, loop_vars, what))
                params[pname] = default
                continue
            if pname not in body:
                if port.required or port.direction == "output":
                    doc = f" ({describe_type(port.type)}: {port.doc})" if port.doc else f" ({describe_type(port.type)})"
                    self.problem(type_source, f"skill '{type_name}' needs port '{pname}'{doc}")
                continue
            raw = body[pname]
            source = self.at(path, body, pname)
            ref = parse_ref(raw)
            if port.direction == "output":
                if ref is None:
                    self.problem(
                        source,
                        f"'{type_name}.{pname}' is an output port: bind it to a {{key}}, got {raw!r}{_quote_hint(raw)}",
                    )
                    continue
                scope.writes.setdefault(ref.key, (port.type, source))
                params[pname] = ref
            elif ref is not None:
                scope.reads.append(_Read(ref, source, port.type, loop_vars, f"port '{type_name}.{pname}'"))
                params[pname] = ref
            else:
                issue = "not a valid {key}" if looks_like_ref(raw) else literal_problem(raw, port.type)
                if issue is not None:
                    self.problem(source, f"'{type_name}.{pname}': {issue}{_quote_hint(raw)}")
                    continue
                params[pname] = coerce_literal(raw, port.type)
        return NodeSpec(type_name, "skill", name, params, source=type_source, skill=cls)

    # References ---------------------------------------------------------------------------------

    def writers_hint(self, key: str) -> str:
        """Which skills write ``{key}`` when their output is left unbound: what a missing wiring lacks."""
        writers = [
            f"{name}.{pname}"
            for name in self.registry
            for pname, port in self.registry.get(name).PORTS.items()
            if port.direction == "output" and port.key == key
        ]
        return f"; {' or '.join(writers)} writes it (add one to this file, or bind the port)" if writers else ""

    def check_references(self, scope: _FileScope) -> None:
        for read in scope.reads:
            key = read.ref.key
            if key in read.loop_vars:
                continue
            provided_type: Any
            if key in scope.parameters:
                provided_type, origin = scope.parameters[key].type, f"parameter '{key}'"
            elif key in scope.writes:
                provided_type, where = scope.writes[key]
                origin = f"'{{{key}}}' (written at line {where.line})"
            else:
                known = sorted({*scope.parameters, *scope.writes, *read.loop_vars})
                hint = did_you_mean(key, known, show=lambda c: "{" + c + "}")
                self.problem(
                    read.source,
                    f"'{{{key}}}' ({read.what}) is not provided by anything: not a parameter of this tree, "
                    f"not written by an output port or subtree, not a for_each variable{hint}{self.writers_hint(key)}",
                )
                continue
            if not compatible(provided_type, read.expected):
                self.problem(
                    read.source,
                    f"{origin} is {describe_type(provided_type)} but {read.what} "
                    f"expects {describe_type(read.expected)}",
                )
        for read in scope.parameter_reads:
            key = read.ref.key
            parameter = scope.parameters.get(key)
            if parameter is None:
                self.problem(
                    read.source,
                    f"{read.what} is fixed when the tree is built: it takes a literal or a tree parameter, "
                    f"and '{{{key}}}' is not a parameter of this tree{did_you_mean(key, list(scope.parameters))}",
                )
            elif not compatible(parameter.type, read.expected):
                self.problem(
                    read.source,
                    f"parameter '{key}' is {parameter.type_name} but {read.what} "
                    f"expects {describe_type(read.expected)}",
                )


def _quote_hint(value: Any) -> str:
    """For ``{key}`` written without quotes, which YAML reads as the mapping ``{key: null}``."""
    if isinstance(value, dict) and len(value) == 1 and next(iter(value.values())) is None:
        key = next(iter(value))
        return f'; unquoted, {{{key}}} is a YAML mapping: write "{{{key}}}" in quotes'
    return ""

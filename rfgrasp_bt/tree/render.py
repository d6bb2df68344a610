"""A tree document as indented text (``rfgrasp show``): parameters, then every node with its bindings."""

from __future__ import annotations

from typing import Any

from .spec import NodeSpec, Ref, TreeDocument

__all__ = ["render_document"]


def render_document(document: TreeDocument, parameters: dict[str, Any] | None = None) -> str:
    """The tree as text; ``parameters`` (resolved values) are shown instead of the defaults."""
    lines = [f"{document.name}: {document.description}" if document.description else document.name]
    lines.append(f"  file: {document.path}")
    if document.scenario:
        lines.append(f"  scenario: {document.scenario}")
    if document.parameters:
        lines.append("parameters:")
        for name, spec in document.parameters.items():
            if parameters is not None and name in parameters:
                value = f" = {parameters[name]!r}"
            else:
                value = " (required)" if spec.required else f" = {spec.default!r}"
            doc = f"  # {spec.doc}" if spec.doc else ""
            lines.append(f"  {name}: {spec.type_name}{value}{doc}")
    if document.outputs:
        lines.append("outputs:")
        for name, spec in document.outputs.items():
            doc = f"  # {spec.doc}" if spec.doc else ""
            lines.append(f"  {name}: {spec.type_name}{doc}")
    lines.append("root:")
    _render(document.root, "  ", "  ", lines)
    return "\n".join(lines)


def _render(node: NodeSpec, first: str, rest: str, lines: list[str]) -> None:
    lines.append(first + _describe(node))
    children: list[NodeSpec] = list(node.children)
    if node.kind == "subtree" and node.subtree is not None:
        children = [node.subtree.root]
    for index, child in enumerate(children):
        last = index == len(children) - 1
        _render(child, rest + ("└── " if last else "├── "), rest + ("    " if last else "│   "), lines)


def _describe(node: NodeSpec) -> str:
    label = node.type_name if node.name == node.type_name else f'{node.type_name} "{node.name}"'
    params = dict(node.params)
    if node.kind == "subtree":
        bindings = params.get("with", {})
        text = ", ".join(f"{k}={_value(v)}" for k, v in bindings.items())
        return f"{label} ({params.get('file')})" + (f" with {text}" if text else "")
    if node.kind in ("sequence", "selector"):
        return label + (" [memory]" if params.get("memory") else " [reactive]")
    if node.kind == "condition":
        key = params.get("key")
        op = params.get("operator")
        return f"{label} {_value(key)} {op}" + (f" {_value(params['value'])}" if "value" in params else "")
    text = " ".join(f"{k}={_value(v)}" for k, v in params.items() if v is not None)
    return f"{label} {text}".rstrip()


def _value(value: Any) -> str:
    return str(value) if isinstance(value, Ref) else repr(value)

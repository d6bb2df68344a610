"""``rfgrasp export-xml``, ``import-xml`` and ``nodes-model``: BehaviorTree.CPP v4 XML for Groot2 (:mod:`.btcpp`)."""

from __future__ import annotations

from pathlib import Path

import click

from .. import registry as _registry
from ..errors import InputError, Problem
from ..yamlpos import read_text
from .btcpp import dump_tree, export_xml, import_xml, nodes_model_xml
from .loader import load_tree

__all__ = ["export_xml_command", "import_xml_command", "nodes_model_command"]

_OUT = click.option("--out", type=click.Path(path_type=Path, dir_okay=False), help="Write here (default: stdout).")


def _emit(text: str, out: Path | None) -> None:
    if out is None:
        click.echo(text, nl=False)
        return
    from ..eval.store import atomic_write_text

    atomic_write_text(out, text)
    click.echo(f"wrote {out}", err=True)


@click.command("export-xml")
@click.argument("tree", type=click.Path(path_type=Path, dir_okay=False))
@_OUT
def export_xml_command(tree: Path, out: Path | None) -> None:
    """Write TREE (and the subtrees it includes) as BehaviorTree.CPP v4 XML with a TreeNodesModel."""
    registry = _registry.default_registry()
    _emit(export_xml(load_tree(tree, registry), registry), out)


@click.command("import-xml")
@click.argument("file", type=click.Path(path_type=Path, dir_okay=False))
@_OUT
def import_xml_command(file: Path, out: Path | None) -> None:
    """Turn BehaviorTree.CPP v4 XML into tree files; subtrees go next to --out, as their _file says."""
    registry = _registry.default_registry()
    files = import_xml(read_text(file), str(file), registry)
    main, *subtrees = files
    if out is None:
        if subtrees:
            message = f"the XML holds subtrees ({', '.join(subtrees)}): give --out FILE to write them next to it"
            raise InputError(Problem(str(file), 1, 1, message))
        click.echo(dump_tree(files[main]), nl=False)
        return
    written = {out: files[main], **{out.parent / name: files[name] for name in subtrees}}
    for path, data in written.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        _emit(dump_tree(data), path)
    load_tree(out, registry)  # what was written must be a valid tree: else exit 2 with its problems


@click.command("nodes-model")
@_OUT
def nodes_model_command(out: Path | None) -> None:
    """Write the TreeNodesModel of every registered skill and node type (Groot2's node palette)."""
    _emit(nodes_model_xml(_registry.default_registry()), out)

"""docs/tree-format.md stays true: its example trees are the files in tests/data, and they behave as shown."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from fakes import ClockWorld

from rfgrasp_bt.runtime import run_tree
from rfgrasp_bt.tree import BUILTIN_NODES, load_tree, validate_tree
from rfgrasp_bt.tree.nodes import ALIASES

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "tree-format.md"
EXAMPLES = sorted((ROOT / "tests" / "data" / "examples").glob("*.yaml"))


def yaml_blocks() -> dict[str, str]:
    """Fenced yaml blocks whose first line names a file: ``# tests/data/...``."""
    blocks = re.findall(r"```yaml\n# (tests/data/\S+)\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    return dict(blocks)


def test_every_example_file_is_in_the_doc_verbatim() -> None:
    blocks = yaml_blocks()
    for path in EXAMPLES:
        name = str(path.relative_to(ROOT))
        assert name in blocks, f"{name} is not shown in {DOC.name}"
        assert blocks[name] == path.read_text(encoding="utf-8"), f"{DOC.name} shows an outdated {name}"
    for name in blocks:
        assert (ROOT / name).exists(), name


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example_validates_and_succeeds(path: Path, registry) -> None:
    assert validate_tree(path, registry) == []
    document = load_tree(path, registry)
    required = {name: "x" for name, spec in document.parameters.items() if spec.required}  # pick.yaml's
    assert run_tree(document, ClockWorld(), parameters=required).status == "SUCCESS"


def test_the_documented_validation_output_is_what_the_validator_says(registry, monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    text = DOC.read_text(encoding="utf-8")
    shown = re.search(r"\$ rfgrasp validate tests/data/bad_tree.yaml\n(.*?)```", text, re.S)
    assert shown is not None
    actual = [str(p) for p in validate_tree("tests/data/bad_tree.yaml", registry)]
    assert shown.group(1).splitlines() == actual


def test_every_built_in_node_type_is_documented() -> None:
    text = DOC.read_text(encoding="utf-8")
    for name in [*BUILTIN_NODES, *ALIASES]:
        assert f"`{name}`" in text, name

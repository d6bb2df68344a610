"""Every tree the package ships validates against the project registry, and its skill-to-skill data is wired."""

from __future__ import annotations

from pathlib import Path

import pytest

from rfgrasp_bt import bundled
from rfgrasp_bt.registry import default_registry
from rfgrasp_bt.tree import validate_tree
from rfgrasp_bt.tree.spec import NodeSpec, Ref

BUNDLED = sorted(bundled.folder("trees").rglob("*.yaml"))


def _skills(spec: NodeSpec) -> list[NodeSpec]:
    """Every skill node of a tree, subtrees included."""
    found = [spec] if spec.kind == "skill" else []
    for child in spec.children:
        found += _skills(child)
    if spec.subtree is not None:
        found += _skills(spec.subtree.root)
    return found


def test_the_package_ships_the_task_trees_and_their_subtrees() -> None:
    names = {p.relative_to(bundled.folder("trees")).as_posix() for p in BUNDLED}
    assert {"single_target.yaml", "soft_cover.yaml", "multi_pile.yaml", "lib/retrieve.yaml"} <= names


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.name)
def test_every_bundled_tree_validates_against_the_registry(path: Path) -> None:
    assert validate_tree(path, default_registry()) == []


def test_the_grasp_report_is_wired_from_attempt_grasp_to_verify_rfid_moved() -> None:
    from rfgrasp_bt.tree import load_tree

    for name in ("single_target", "multi_pile"):
        document = load_tree(bundled.find(name, "tree"), default_registry())  # type: ignore[arg-type]
        skills = {spec.type_name: spec for spec in _skills(document.root)}
        written = skills["attempt_grasp"].params["report"]
        assert written == Ref("grasp_report") == skills["verify_rfid_moved"].params["report"], name


def test_a_tree_that_loses_the_grasp_report_wiring_is_refused_where_the_report_is_read(tmp_path: Path) -> None:
    path = tmp_path / "verify_only.yaml"
    path.write_text(
        "tree: verify_only\nroot:\n  sequence:\n    memory: true\n    children:\n"
        '      - attempt_grasp: {report: "{first_report}"}\n'
        '      - verify_rfid_moved: {tag: "E200"}\n'
    )
    (problem,) = validate_tree(path, default_registry())
    assert (problem.line, problem.col) == (7, 9)
    assert problem.message == (
        "'{grasp_report}' (port 'verify_rfid_moved.report', unbound) is not provided by anything: not a parameter "
        "of this tree, not written by an output port or subtree, not a for_each variable; did you mean "
        "{first_report}?; attempt_grasp.report writes it (add one to this file, or bind the port)"
    )

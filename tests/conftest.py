"""Shared fixtures: a clean py_trees blackboard for every test, fake skills and a fake world."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import py_trees
import pytest
from fake_skills import fake_registry
from fakes import ClockWorld

import rfgrasp_bt.registry
from rfgrasp_bt.registry import SkillRegistry

DATA = Path(__file__).parent / "data"


@pytest.fixture(autouse=True)
def clean_blackboard() -> Iterator[None]:
    """py_trees' blackboard is process-global: every test starts and ends with an empty one."""
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


@pytest.fixture
def registry() -> SkillRegistry:
    """A registry holding only the fake skills of tests/fake_skills.py."""
    return fake_registry()


@pytest.fixture
def use_fake_registry(monkeypatch: pytest.MonkeyPatch, registry: SkillRegistry) -> SkillRegistry:
    """Make the fake registry the default one (what the CLI and load_tree use without an argument)."""
    monkeypatch.setattr(rfgrasp_bt.registry, "default_registry", lambda: registry)
    return registry


@pytest.fixture
def world() -> ClockWorld:
    return ClockWorld()


@pytest.fixture
def data_dir() -> Path:
    return DATA


@pytest.fixture
def write_tree(tmp_path: Path):  # noqa: ANN201 - a factory fixture
    """Write YAML text to a file in a temporary folder and return its path."""

    def write(text: str, name: str = "tree.yaml") -> Path:
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        return path

    return write


@pytest.fixture
def run_text(write_tree, registry: SkillRegistry):  # noqa: ANN201 - a factory fixture
    """Write a tree, run it on a fresh fake world with the fake skills; return (result, world)."""
    from rfgrasp_bt.runtime import RunLimits, run_tree
    from rfgrasp_bt.tree import load_tree

    def run(
        text: str, parameters: dict | None = None, limits: RunLimits | None = None, world: ClockWorld | None = None
    ):
        world = world or ClockWorld()
        document = load_tree(write_tree(text), registry)
        result = run_tree(document, world, parameters=parameters, limits=limits or RunLimits(max_ticks=200))
        return result, world

    return run

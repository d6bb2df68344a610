"""The skill registry: registration rules, duplicates, entry-point plugins, and what the tree loader sees."""

from __future__ import annotations

import importlib.metadata
import sys
import types
from pathlib import Path

import pytest
from fake_skills import FailWith

from rfgrasp_bt.registry import ENTRY_POINT_GROUP, RegistryError, SkillRegistry
from rfgrasp_bt.skill import InputPort, OutputPort, Skill, Status
from rfgrasp_bt.tree import load_tree


def make_skill(skill_name: str, module: str = __name__, ports: dict | None = None) -> type[Skill]:
    def update(self) -> Status:
        return Status.SUCCESS

    namespace = {"NAME": skill_name, "PORTS": ports or {}, "update": update, "__module__": module}
    return type(f"Skill_{skill_name}", (Skill,), namespace)


def test_registered_skills_are_found_by_name_with_suggestions(registry) -> None:
    assert registry.get("fail_with") is FailWith
    assert "fail_with" in registry and "fail_with" in registry.names()
    with pytest.raises(RegistryError, match="unknown skill 'fail_wth'; did you mean 'fail_with'"):
        registry.get("fail_wth")


def test_duplicate_names_are_errors_naming_both_origins() -> None:
    registry = SkillRegistry()
    registry.register(make_skill("grasp"))
    registry.register(registry.get("grasp"))  # the same class again is harmless
    with pytest.raises(RegistryError, match=r"duplicate skill name 'grasp': registered by .*Skill_grasp, again by"):
        registry.register(make_skill("grasp"))


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (make_skill(""), "NAME must be a snake_case identifier"),
        (make_skill("bad-name"), "NAME must be a snake_case identifier"),
        (make_skill("uses_name", ports={"name": InputPort(str)}), "'name' cannot be a port name"),
        (make_skill("raw_port", ports={"speed": 1.0}), r"PORTS\['speed'\] must be an InputPort"),
        (object, "is not a Skill subclass"),
    ],
)
def test_malformed_skills_are_rejected(cls: type, message: str) -> None:
    with pytest.raises(RegistryError, match=message):
        SkillRegistry().register(cls)


class _EntryPoint:
    """Stands in for importlib.metadata.EntryPoint (name, value, load)."""

    def __init__(self, name: str, value: str, target: object) -> None:
        self.name, self.value, self.target = name, value, target

    def load(self) -> object:
        if isinstance(self.target, Exception):
            raise self.target
        return self.target


def _entry_points(monkeypatch: pytest.MonkeyPatch, *points: _EntryPoint) -> None:
    def entry_points(group: str) -> list[_EntryPoint]:
        return list(points) if group == ENTRY_POINT_GROUP else []

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)


def test_entry_points_add_a_class_or_every_skill_of_a_module(monkeypatch: pytest.MonkeyPatch) -> None:
    plugin = types.ModuleType("acme_skills")
    plugin.Scan = make_skill("acme_scan", "acme_skills", {"area": InputPort(float, 1.0), "result": OutputPort(str)})  # type: ignore[attr-defined]
    plugin.Wave = make_skill("acme_wave", "acme_skills")  # type: ignore[attr-defined]
    plugin.Imported = FailWith  # type: ignore[attr-defined] # imported from elsewhere: not the plugin's to register
    _entry_points(
        monkeypatch,
        _EntryPoint("acme", "acme_skills", plugin),
        _EntryPoint("polish", "polish_pkg:Polish", make_skill("polish")),
    )
    registry = SkillRegistry()
    registry.load_entry_points()
    assert registry.names() == ["acme_scan", "acme_wave", "polish"]
    assert registry.origin("acme_scan") == "entry point 'acme' (acme_skills)"


def test_an_entry_point_that_duplicates_a_skill_is_an_error(monkeypatch: pytest.MonkeyPatch, registry) -> None:
    _entry_points(monkeypatch, _EntryPoint("clash", "clash:FailWith", make_skill("fail_with")))
    with pytest.raises(RegistryError, match="duplicate skill name 'fail_with'.*again by entry point 'clash'"):
        registry.load_entry_points()


def test_a_broken_entry_point_says_which_one(monkeypatch: pytest.MonkeyPatch) -> None:
    _entry_points(monkeypatch, _EntryPoint("broken", "broken_pkg", ImportError("No module named 'broken_pkg'")))
    with pytest.raises(RegistryError, match="entry point 'broken = broken_pkg' failed to load: No module named"):
        SkillRegistry().load_entry_points()


def test_a_real_dist_info_entry_point_is_loaded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A package installed the ordinary way: a module and a dist-info folder with entry_points.txt."""
    (tmp_path / "tiny_plugin.py").write_text(
        "from rfgrasp_bt.skill import InputPort, Skill, Status\n\n\n"
        "class Beep(Skill):\n"
        "    '''Say beep.'''\n\n"
        "    NAME = 'tiny_beep'\n"
        "    PORTS = {'times': InputPort(int, 1, 'how often')}\n\n"
        "    def update(self) -> Status:\n"
        "        return Status.SUCCESS\n"
    )
    dist = tmp_path / "tiny_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: tiny-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\ntiny = tiny_plugin\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        registry = SkillRegistry()
        registry.load_entry_points()
        assert "tiny_beep" in registry
        assert registry.get("tiny_beep").describe()["ports"]["times"]["doc"] == "how often"
    finally:
        sys.modules.pop("tiny_plugin", None)


def test_the_loader_uses_the_default_registry_when_none_is_given(use_fake_registry, write_tree) -> None:
    document = load_tree(write_tree("tree: t\nroot:\n  fail_with: {}\n"))
    assert document.root.skill is FailWith


def test_describe_is_machine_readable() -> None:
    description = FailWith.describe()
    assert description == {
        "name": "fail_with",
        "doc": "Fail at once with a feedback message.",
        "condition": False,
        "ports": {
            "message": {
                "type": "str",
                "direction": "input",
                "required": False,
                "default": "failed",
                "doc": "the feedback message",
            }
        },
    }

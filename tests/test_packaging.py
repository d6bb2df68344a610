"""The wheel holds the task trees, scenarios and grasp models, and an installed (non-editable) copy finds
them by name from any folder; Ray ships the same files to its nodes."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from rfgrasp_bt import bundled

ROOT = Path(__file__).resolve().parents[1]
#: One worker builds the wheel: two concurrent builds of one source tree share its build/ and egg-info and
#: fail (seen under pytest-xdist when the module's tests landed on both workers).
pytestmark = pytest.mark.xdist_group("packaging")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(out), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (found,) = out.glob("rfgrasp_bt-*.whl")
    return found


def shipped_data() -> set[str]:
    """Every tree, scenario and model file of the repository, as the installed package names it."""
    files = {f"rfgrasp_bt/trees/{p.relative_to(ROOT / 'trees')}" for p in (ROOT / "trees").rglob("*.yaml")}
    files |= {f"rfgrasp_bt/sim/scenarios/{p.name}" for p in (ROOT / "sim" / "scenarios").glob("*.yaml")}
    files |= {f"rfgrasp_bt/models/{p.name}" for p in (ROOT / "rfgrasp_bt" / "models").iterdir()}
    return files


def test_the_wheel_holds_every_tree_scenario_and_model(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    data = shipped_data()
    assert {"rfgrasp_bt/trees/single_target.yaml", "rfgrasp_bt/trees/lib/retrieve.yaml"} <= data
    assert {"rfgrasp_bt/sim/scenarios/soft_cover.yaml", "rfgrasp_bt/models/grasp_rf.pt"} <= data
    assert data <= names, sorted(data - names)
    assert "rfgrasp_bt/eval/suites/paper.yaml" in names


def test_ray_ships_what_the_wheel_holds(wheel: Path) -> None:
    from rfgrasp_bt.eval.raycluster import StagedPackage

    in_wheel = {n for n in zipfile.ZipFile(wheel).namelist() if n.startswith("rfgrasp_bt/")}
    staged = StagedPackage()
    try:
        shipped = {f"rfgrasp_bt/{p.relative_to(staged.path).as_posix()}" for p in staged.path.rglob("*") if p.is_file()}
    finally:
        staged.close()
    assert shipped == in_wheel


def test_an_installed_copy_validates_a_bundled_tree_from_outside_the_repository(wheel: Path, tmp_path: Path) -> None:
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}
    script = "import sys, rfgrasp_bt; from rfgrasp_bt.cli import main; print(rfgrasp_bt.__file__); main()"
    run = subprocess.run(
        [sys.executable, "-c", script, "validate", "single_target", "soft_cover"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert Path(lines[0]).is_relative_to(target)  # the installed copy, not this checkout
    assert lines[1:] == ["single_target: ok", "soft_cover: ok"]
    shown = subprocess.run(
        [sys.executable, "-c", script, "show", "multi_pile"], cwd=elsewhere, env=env, capture_output=True, text=True
    )
    assert shown.returncode == 0, shown.stderr
    assert f"file: {target / 'rfgrasp_bt' / 'trees' / 'multi_pile.yaml'}" in shown.stdout


def test_bundled_names_and_repository_paths_resolve_to_the_same_file(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    by_name = bundled.find("single_target", "tree")
    assert by_name is not None and by_name == bundled.find("trees/single_target.yaml", "tree")
    assert bundled.portable(by_name) == "trees/single_target.yaml"
    assert bundled.locate("trees/single_target.yaml") == by_name
    assert bundled.find("soft_cover", "scenario") == bundled.locate("sim/scenarios/soft_cover.yaml")
    assert bundled.find("nothing", "tree") is None

"""Cell files and the command line's world options: bad input is path:line:col, exit 2, no traceback."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from rfgrasp_bt import worlds
from rfgrasp_bt.cli import main
from rfgrasp_bt.errors import InputError
from rfgrasp_bt.hw.cell import load_cell
from rfgrasp_bt.hw.handeye import calibrate_hand_eye
from rfgrasp_bt.hw.ur import pose_to_ur

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "cells" / "example.yaml"


def test_the_example_cell_file_loads():
    cell = load_cell(EXAMPLE)
    assert cell.robot.host == "192.168.1.10" and cell.robot.joint_speed == 0.5
    assert [a.id for a in cell.rfid.antennas] == [1, 2, 3, 4, 5, 6]
    assert cell.rfid.tags["E200-0000-0001"]["epc"] == "e20000000000000000000001"
    assert np.allclose(cell.camera.hand_eye[:3, 3], [0.0, 0.075, 0.045])
    assert cell.in_workspace(np.array([0.0, 0.0, 0.3])) and not cell.in_workspace(np.array([0.0, 0.0, 1.0]))
    assert set(cell.places) == {"set_aside"}


def test_every_problem_of_a_cell_file_is_reported_at_its_position(tmp_path):
    bad = tmp_path / "cell.yaml"
    bad.write_text(
        textwrap.dedent(
            """\
            robot:
              host: 10.0.0.1
              joint_speed: 9.0
              gripper: {type: vacuum}
            rfid:
              host: 10.0.0.2
              antennas:
                - {id: 1, position: [0, 0]}
              tags: {cup: {epc: "xyz"}}
            colour: red
            """
        )
    )
    with pytest.raises(InputError) as caught:
        load_cell(bad)
    messages = [str(p) for p in caught.value.problems]
    assert f"{bad}:3:16: robot.joint_speed = 9.0 is outside [0.01, 3.14159]" in messages
    assert any(
        m.startswith(f"{bad}:4:19: unknown robot.gripper.type 'vacuum' (valid: robotiq_socket, tool_io)")
        for m in messages
    )
    assert any(m.startswith(f"{bad}:8:25: rfid.antennas[0].position must be a list of 3 numbers") for m in messages)
    assert f"{bad}:8:5: rfid.antennas: a 3D position needs at least 4 antennas" in messages
    assert any(m.startswith(f"{bad}:9:21: rfid.tags.cup.epc must be an EPC-96") for m in messages)
    assert any(m.startswith(f"{bad}:10:1: the cell has no 'colour' (valid: camera,") for m in messages)


def test_the_run_command_checks_world_options_with_exit_code_2(tmp_path):
    runner = CliRunner()
    unknown = runner.invoke(main, ["run", "single_target", "--world", "mars"])
    assert unknown.exit_code == 2 and "unknown world 'mars' (choose from: sim, ur)" in unknown.output
    missing = runner.invoke(main, ["run", "single_target", "--world", "ur"])
    assert missing.exit_code == 2 and "needs a cell file: --config CELL.yaml" in missing.output
    dry = runner.invoke(main, ["run", "single_target", "--dry-run"])
    assert dry.exit_code == 2 and "'sim' world has no dry run" in dry.output
    bad = tmp_path / "cell.yaml"
    bad.write_text("robot: {host: 10.0.0.1}\nrfid: [1, 2]\n")
    result = runner.invoke(main, ["run", "single_target", "--world", "ur", "--config", str(bad)])
    assert result.exit_code == 2
    assert f"{bad}:2:7: rfid must be a mapping, got" in result.output
    assert "missing required" not in result.output
    assert "Traceback" not in result.output


def test_an_unreachable_cell_is_one_error_line_and_exit_1(tmp_path):
    cell = tmp_path / "cell.yaml"
    cell.write_text(EXAMPLE.read_text().replace("192.168.1.10", "127.0.0.1"))  # no dashboard server there
    result = CliRunner().invoke(main, ["run", "single_target", "--world", "ur", "--config", str(cell)])
    assert result.exit_code == 1
    assert "HardwareFault: cannot connect to the UR dashboard server at 127.0.0.1:29999" in result.output
    assert "Traceback" not in result.output


def test_world_plugins_come_from_entry_points_too(monkeypatch):
    plugin = worlds.WorldPlugin(lambda request: None, "a test world", needs_config=True)

    class EntryPoint:
        name, value = "lab", "tests:plugin"

        def load(self):
            return plugin

    monkeypatch.setattr(worlds, "_entry_points", lambda: {"lab": EntryPoint()})
    assert worlds.world_names() == ["lab", "sim", "ur"]
    assert worlds.get_world("lab") is plugin


def _pose(rotvec, position):
    from rfgrasp_bt.hw.ur import ur_to_pose

    return ur_to_pose([*position, *rotvec])


def test_hand_eye_calibration_recovers_the_mount_from_noisy_synthetic_poses():
    rng = np.random.default_rng(0)
    X = _pose([0.1, -0.2, 0.3], [0.01, 0.075, 0.045])  # flange -> camera
    target = _pose([0.0, 0.0, 0.5], [0.4, 0.1, 0.0])  # target in the base frame
    flanges, seen = [], []
    for _ in range(12):
        G = _pose(rng.normal(0, 0.6, 3), rng.uniform([-0.3, -0.3, 0.3], [0.3, 0.3, 0.6]))
        C = np.linalg.inv(G @ X) @ target  # the target in the camera frame
        C = C @ _pose(rng.normal(0, 0.002, 3), rng.normal(0, 0.001, 3))  # detection noise
        flanges.append(G)
        seen.append(C)
    estimate = calibrate_hand_eye(flanges, seen)
    assert np.linalg.norm(estimate[:3, 3] - X[:3, 3]) < 0.003
    assert np.degrees(np.linalg.norm(pose_to_ur(np.linalg.inv(estimate) @ X)[3:])) < 0.5
    with pytest.raises(ValueError, match="at least 3 samples"):
        calibrate_hand_eye(flanges[:2], seen[:2])


def test_the_hand_eye_command_prints_the_cell_files_block(tmp_path):
    X = _pose([0.0, 0.0, 0.0], [0.0, 0.075, 0.045])
    target = _pose([0.0, 0.0, 0.0], [0.4, 0.0, 0.0])
    rng = np.random.default_rng(1)
    lines = ["samples:"]
    for _ in range(6):
        G = _pose(rng.normal(0, 0.5, 3), rng.uniform(0.2, 0.5, 3))
        C = np.linalg.inv(G @ X) @ target
        lines.append(f"  - {{flange: {pose_to_ur(G)}, target: {pose_to_ur(C)}}}")
    samples = tmp_path / "samples.yaml"
    samples.write_text("\n".join(lines) + "\n")
    result = CliRunner().invoke(main, ["hand-eye", str(samples)])
    assert result.exit_code == 0, result.output
    assert "    position: [0.00000, 0.07500, 0.04500]" in result.output
    samples.write_text("samples:\n  - {flange: [1, 2, 3]}\n")
    bad = CliRunner().invoke(main, ["hand-eye", str(samples)])
    assert bad.exit_code == 2 and f"{samples}:2:5: samples[0] needs flange and target" in bad.output


def test_the_core_runs_without_the_hw_extra():
    """With the vendor libraries absent, the worlds and adapters import, and connecting says what to install."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "for name in ('rtde_control', 'rtde_receive', 'rtde_io', 'pyrealsense2', 'sllurp', 'sllurp.llrp'):\n"
        "    sys.modules[name] = None\n"
        "import rfgrasp_bt.worlds, rfgrasp_bt.hw.world, rfgrasp_bt.cli\n"
        "from rfgrasp_bt.hw.cell import load_cell\n"
        "from rfgrasp_bt.hw.ur import connect_ur\n"
        "from rfgrasp_bt.interfaces import HardwareFault\n"
        "try:\n"
        f"    connect_ur(load_cell({str(EXAMPLE)!r}), gripper=None)\n"
        "except HardwareFault as exc:\n"
        "    print(exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "ur-rtde is not installed" in out.stdout and "pip install 'rfgrasp-bt[hw]'" in out.stdout

"""Hostile and mistaken input: alias bombs, huge or non-UTF-8 files, out-of-range --set values,
container type mismatches, Ctrl-C at start-up, and the hints the messages give."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from fake_skills import FAKE_SKILLS

import rfgrasp_bt.cli as cli
from rfgrasp_bt.errors import InputError
from rfgrasp_bt.interfaces import TagEstimate
from rfgrasp_bt.registry import SkillRegistry
from rfgrasp_bt.skill import InputPort, OutputPort, Skill, Status
from rfgrasp_bt.tree import validate_tree
from rfgrasp_bt.yamlpos import MAX_EXPANDED_NODES, MAX_FILE_BYTES, load, load_text

ROOT = Path(__file__).resolve().parents[1]


def invoke(*args: str):
    return CliRunner().invoke(cli.main, list(args), catch_exceptions=False)


def node_bomb(levels: int = 9) -> str:
    """Under 1 KiB of YAML whose aliases expand to 9**levels nodes."""
    lines = ["tree: bomb", "x0: &a0 [{fail_with: {}}]"]
    lines += [f"x{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, levels + 1)]
    lines.append(f"root: {{sequence: {{memory: true, children: *a{levels}}}}}")
    return "\n".join(lines) + "\n"


def parameter_bomb(levels: int = 9) -> str:
    anchors = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    anchors += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, levels + 1)]
    return (
        "tree: bomb\nanchors: &unused\n"
        + "".join(f"  {line}\n" for line in anchors)
        + f"parameters:\n  p: {{type: list, default: *a{levels}}}\nroot: {{fail_with: {{}}}}\n"
    )


@pytest.mark.parametrize("text", [node_bomb(), parameter_bomb()], ids=["in nodes", "in a parameter default"])
def test_alias_bombs_are_refused_at_the_alias_with_exit_2(use_fake_registry, tmp_path: Path, text: str) -> None:
    assert len(text) < 1024
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    result = invoke("validate", str(path))
    assert result.exit_code == 2
    message = result.output.strip()
    assert message.startswith(f"{path}:") and f"past {MAX_EXPANDED_NODES} nodes" in message
    line, col = (int(part) for part in message.split(":")[1:3])
    assert text.splitlines()[line - 1][col - 1] == "*"  # it points at the alias
    for command in ("show", "run"):
        assert invoke(command, str(path)).exit_code == 2


def test_an_alias_bomb_stays_within_bounded_memory(tmp_path: Path) -> None:
    """In a child process limited to 1 GiB of address space (the unbounded load took 2.9 GB)."""
    path = tmp_path / "bomb.yaml"
    path.write_text(node_bomb(levels=12))
    code = textwrap.dedent(
        f"""
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))
        from rfgrasp_bt.errors import InputError
        from rfgrasp_bt.yamlpos import load
        try:
            load({str(path)!r})
        except InputError as exc:
            print(exc)
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert "aliases expand" in done.stdout


def test_plain_aliases_still_work() -> None:
    data = load_text("base: &b {memory: true}\nroot: {sequence: *b}\nlist: [*b, *b]\n")
    assert data["root"] == {"sequence": {"memory": True}} and data["list"][1] == {"memory": True}


def test_deep_nesting_and_huge_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="nested deeper than"):
        load_text("x: " + "[" * 500 + "]" * 500)
    huge = tmp_path / "huge.yaml"
    huge.write_text("# " + "x" * MAX_FILE_BYTES)
    with pytest.raises(InputError, match=f"larger than {MAX_FILE_BYTES} bytes"):
        load(huge)


def test_a_non_utf8_tree_exits_2_naming_the_file_and_the_byte(use_fake_registry, tmp_path: Path) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes("tree: t\ndescription: caf\xe9\nroot: {fail_with: {}}\n".encode("latin-1"))
    result = invoke("validate", str(path))
    assert result.exit_code == 2
    assert result.output.strip() == f"{path}:2:17: not UTF-8 text: byte 0xe9 cannot be decoded (save the file as UTF-8)"


def test_a_non_utf8_scenario_is_bad_input_naming_its_path(tmp_path: Path) -> None:
    from rfgrasp_bt.sim import load_scenario

    path = tmp_path / "scene.yaml"
    path.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(InputError, match=f"{path}:1:7: not UTF-8"):
        load_scenario(path)


RANGED = """\
tree: ranged
parameters:
  a: {type: int, default: 2}
  s: {type: float, default: 1.0}
  n: {type: int, default: 1}
root:
  retry:
    attempts: "{a}"
    child:
      repeat:
        count: "{n}"
        child:
          timeout: {seconds: "{s}", child: {succeed_after: {ticks: 1}}}
"""


@pytest.mark.parametrize(
    ("assignment", "message"),
    [
        ("a=0", "'retry.attempts' must be >= 1, got 0 (from parameter 'a')"),
        ("s=-5", "'timeout.seconds' must be > 0, got -5.0 (from parameter 's')"),
        ("n=0", "'repeat.count' must be >= 1 or -1 (forever), got 0 (from parameter 'n')"),
    ],
)
def test_out_of_range_set_values_exit_2_naming_parameter_and_rule(
    use_fake_registry, tmp_path: Path, assignment: str, message: str
) -> None:
    path = tmp_path / "ranged.yaml"
    path.write_text(RANGED)
    result = invoke("run", str(path), "--scenario", "s.yaml", "--set", assignment)
    assert result.exit_code == 2
    assert message in result.output and str(path) in result.output


class Floats(Skill):
    NAME = "floats"
    PORTS = {"values": InputPort(list[float]), "table": InputPort(dict, {}), "tag": InputPort(TagEstimate, None)}

    def update(self) -> Status:
        return Status.SUCCESS


class Producer(Skill):
    NAME = "producer"
    PORTS = {
        "text": OutputPort(str),
        "number": OutputPort(int),
        "items": OutputPort(list),
        "names": OutputPort(list[str]),
        "reals": OutputPort(list[float]),
        "anything": OutputPort(Any),
    }

    def update(self) -> Status:
        return Status.SUCCESS


def container_registry() -> SkillRegistry:
    registry = SkillRegistry()
    for cls in [*FAKE_SKILLS, Floats, Producer]:
        registry.register(cls)
    return registry


def container_tree(bindings: str) -> str:
    return (
        "tree: t\nroot:\n  sequence:\n    memory: true\n    children:\n"
        "      - producer: {text: '{t}', number: '{n}', items: '{i}', names: '{ns}', reals: '{r}', anything: '{x}'}\n"
        f"      - floats: {{{bindings}}}\n"
    )


@pytest.mark.parametrize(
    ("bindings", "message"),
    [
        ("values: '{t}'", "'{t}' (written at line 6) is str but port 'floats.values' expects list[float]"),
        ("values: '{ns}'", "is list[str] but port 'floats.values' expects list[float]"),
        ("values: '{r}', table: '{n}'", "is int but port 'floats.table' expects dict"),
        ("values: '{r}', tag: '{i}'", "is list but port 'floats.tag' expects TagEstimate"),
    ],
)
def test_container_type_mismatches_are_reported(write_tree, bindings: str, message: str) -> None:
    problems = validate_tree(write_tree(container_tree(bindings)), container_registry())
    assert [p.message for p in problems if message in p.message], problems


@pytest.mark.parametrize("bindings", ["values: '{r}'", "values: '{i}'", "values: '{x}', table: '{x}', tag: '{x}'"])
def test_compatible_containers_pass(write_tree, bindings: str) -> None:
    assert validate_tree(write_tree(container_tree(bindings)), container_registry()) == []


@pytest.mark.parametrize(
    ("text", "hint"),
    [
        (
            "tree: t\nparameters:\n  tags: {type: list, doc: a, b in order}\nroot: {fail_with: {}}\n",
            'quote a value that holds one (doc: "a, b in order")',
        ),
        (
            "tree: t\nroot:\n  locate_tag: {tag: x, estimate: {est}}\n",
            'unquoted, {est} is a YAML mapping: write "{est}" in quotes',
        ),
        ("tree: t\nroot:\n\tfail_with: {}\n", "(YAML indents with spaces, not tabs)"),
    ],
    ids=["comma in a flow mapping", "unquoted reference", "tab"],
)
def test_common_mistakes_get_a_hint(write_tree, registry, text: str, hint: str) -> None:
    problems = validate_tree(write_tree(text), registry)
    assert any(hint in p.message for p in problems), problems


def test_a_missing_relative_scenario_says_where_it_looked(use_fake_registry, write_tree) -> None:
    path = write_tree("tree: t\nscenario: nowhere.yaml\nroot: {fail_with: {}}\n", "sub/t.yaml")
    result = invoke("run", str(path))
    assert result.exit_code == 2
    assert f"{path}:2:11: scenario 'nowhere.yaml' not found; looked in {path.parent}" in result.output


def test_a_failure_inside_for_each_names_the_item(run_text) -> None:
    result, _ = run_text(
        "tree: t\nroot:\n  for_each:\n    name: each\n    items: [a, b, c]\n    as: x\n    child:\n"
        "      sequence:\n        memory: true\n        children:\n"
        "          - condition: {key: '{x}', not_equals: b}\n"
    )
    assert result.status == "FAILURE"
    assert "[each: item 2 ('b')]" in result.failure.message


def _interrupt_after(delay: float, tree: Path) -> int:
    """SIGINT ``delay`` s into the command's start-up (after ``rfgrasp_bt.cli`` is loaded: it prints 'ready')."""
    # 'ready' once the CLI module is loaded: before it, only the interpreter and the import machinery run,
    # and how long they take depends on the machine's load, not on the project.
    code = "from rfgrasp_bt.cli import main\nprint('ready', flush=True)\nmain()"
    process = subprocess.Popen(
        [sys.executable, "-c", code, "validate", str(tree)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
        # A child inherits an ignored SIGINT, and Python then leaves it ignored: whatever a test run before this
        # one left behind in the worker process (the suite's order decides), the CLI must start as from a shell.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert process.stdout is not None and process.stdout.readline() == b"ready\n"
    time.sleep(delay)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert b"Traceback" not in err and b"Aborted!" not in err, err
    return process.returncode


@pytest.mark.slow
def test_ctrl_c_during_start_up_exits_130(tmp_path: Path) -> None:
    """Interrupted while importing, loading skills or reading the tree: always 130, never click's 'Aborted!'.

    Before ``rfgrasp_bt.cli`` starts running (the interpreter's own start-up, site, and the import
    system locating the module) nothing of ours can catch the signal, so the delays count from the
    moment ``rfgrasp_bt.cli`` is loaded.
    """
    tree = tmp_path / "slow.yaml"  # a tree big enough that loading it takes a while
    children = "".join(f"      - record: {{value: {i}}}\n" for i in range(3000))
    tree.write_text(f"tree: slow\nroot:\n  sequence:\n    memory: true\n    children:\n{children}")
    codes = {_interrupt_after(delay, tree) for delay in (0.1, 0.3, 0.6, 1.0)}
    assert codes == {130}

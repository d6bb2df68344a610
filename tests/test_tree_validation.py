"""Every class of tree-file problem, reported all at once as path:line:col: message."""

from __future__ import annotations

import pytest

from rfgrasp_bt.errors import InputError
from rfgrasp_bt.tree import load_tree, parse_assignments, resolve_parameters, validate_tree


def problems(write_tree, registry, text: str) -> list[tuple[int, int, str]]:
    path = write_tree(text)
    found = validate_tree(path, registry)
    assert all(p.path == str(path) for p in found)
    return [(p.line, p.col, p.message) for p in found]


def test_a_valid_tree_has_no_problems(write_tree, registry) -> None:
    assert problems(write_tree, registry, "tree: ok\nroot:\n  record: {value: 1}\n") == []


def test_yaml_syntax_error_has_its_position(write_tree, registry) -> None:
    (found,) = problems(write_tree, registry, "tree: t\nroot:\n  record: {value: [1, 2}\n")
    assert found[:2] == (3, 24) and found[2].startswith("YAML syntax:")


def test_duplicate_keys_are_syntax_errors(write_tree, registry) -> None:
    (found,) = problems(write_tree, registry, "tree: t\nroot:\n  record: {value: 1}\nroot:\n  record: {value: 2}\n")
    assert found == (4, 1, "YAML syntax: duplicate key 'root' (first at line 2)")


def test_python_tags_are_never_constructed(write_tree, registry, tmp_path) -> None:
    marker = tmp_path / "pwned"
    text = f"tree: t\nroot:\n  record: {{value: !!python/object/apply:os.system ['touch {marker}']}}\n"
    (found,) = problems(write_tree, registry, text)
    assert found[:2] == (3, 19) and "python/object/apply" in found[2]
    assert not marker.exists()


def test_file_layout_problems(write_tree, registry) -> None:
    assert problems(write_tree, registry, "- a\n- b\n") == [
        (1, 1, "a tree file is a mapping with keys tree, description, parameters, root")
    ]
    assert problems(write_tree, registry, "tre: t\nroot:\n  record: {value: 1}\n") == [
        (
            1,
            1,
            "a tree file has no 'tre'; did you mean 'tree'? "
            "(valid: tree, description, scenario, parameters, outputs, root)",
        ),
        (1, 1, "'tree:' must name the tree (a non-empty string)"),
    ]
    assert problems(write_tree, registry, "tree: t\n") == [(1, 1, "the tree file has no 'root:' node")]


def test_node_shape_problems(write_tree, registry) -> None:
    text = """tree: t
root:
  sequence:
    memory: true
    children:
      - record: {value: 1}
        fail_with: {}
      - record
      - sequence: {children: [{record: {value: 1}}]}
      - retry: {attempts: 2}
      - selector: {memory: false, children: []}
"""
    assert problems(write_tree, registry, text) == [
        (
            6,
            9,
            "a node is a mapping with exactly one key, its type (found keys record, fail_with); check the indentation",
        ),
        (8, 9, "a node is a one-key mapping; write 'record: {...}' (or 'record: {}')"),
        (
            9,
            9,
            "'sequence' needs 'memory' (true: resume at the running child; "
            "false: re-check from the first child every tick)",
        ),
        (10, 9, "'retry' needs 'child:', one node"),
        (11, 9, "'selector' needs 'children:', a list of nodes"),
    ]


def test_unknown_node_types_suggest_the_closest_names(write_tree, registry) -> None:
    text = "tree: t\nroot:\n  sequense:\n    memory: true\n    children:\n      - locate_tg: {tag: a}\n"
    assert problems(write_tree, registry, text) == [
        (3, 3, "unknown node type 'sequense'; did you mean 'sequence'?"),
    ]
    text = "tree: t\nroot:\n  sequence:\n    memory: true\n    children:\n      - locate_tg: {tag: a}\n"
    assert problems(write_tree, registry, text) == [
        (6, 9, "unknown node type 'locate_tg'; did you mean 'locate_tag'?"),
    ]


def test_port_problems(write_tree, registry) -> None:
    text = """tree: t
root:
  sequence:
    memory: true
    children:
      - locate_tag: {tga: a, estimate: "{e}"}
      - locate_tag: {tag: a, estimate: here}
      - typed: {speed: fast, count: 1.5, mode: medium, flag: 1, estimate: 3, names: [a, 2], point: [1, x]}
      - record: {value: "{not a key}"}
"""
    assert problems(write_tree, registry, text) == [
        (6, 9, "skill 'locate_tag' needs port 'tag' (str: EPC)"),
        (6, 22, "skill 'locate_tag' has no port 'tga'; did you mean 'tag'? (ports: tag, estimate)"),
        (7, 40, "'locate_tag.estimate' is an output port: bind it to a {key}, got 'here'"),
        (8, 24, "'typed.speed': expected float, got str 'fast'"),
        (8, 37, "'typed.count': expected int, got float 1.5"),
        (8, 48, "'typed.mode': expected one of 'fast' | 'slow', got 'medium'"),
        (8, 62, "'typed.flag': expected bool, got int 1"),
        (8, 75, "'typed.estimate': expected TagEstimate | None, got int 3"),
        (8, 85, "'typed.names': item 1: expected str, got int 2"),
        (8, 100, "'typed.point': expected a list of numbers (array), got list"),
        (9, 25, "'record.value': not a valid {key}"),
    ]


def test_references_nothing_provides(write_tree, registry) -> None:
    text = """tree: t
parameters:
  target: {type: str, default: a}
root:
  sequence:
    memory: true
    children:
      - locate_tag: {tag: "{targt}", estimate: "{estimate}"}
      - record: {value: "{estimat}"}
      - for_each: {items: [1, 2], as: item, child: {record: {value: "{item}"}}}
      - record: {value: "{item}"}
      - record: {value: "{estimate}"}
      - record: {value: "{target}"}
"""
    assert problems(write_tree, registry, text) == [
        (
            8,
            27,
            "'{targt}' (port 'locate_tag.tag') is not provided by anything: not a parameter of this tree, "
            "not written by an output port or subtree, not a for_each variable; did you mean {target}?",
        ),
        (
            9,
            25,
            "'{estimat}' (port 'record.value') is not provided by anything: not a parameter of this tree, "
            "not written by an output port or subtree, not a for_each variable; did you mean {estimate}?",
        ),
        (
            11,
            25,
            "'{item}' (port 'record.value') is not provided by anything: not a parameter of this tree, "
            "not written by an output port or subtree, not a for_each variable",
        ),
    ]


def test_reference_types_must_match_the_port(write_tree, registry) -> None:
    text = """tree: t
parameters:
  n: {type: int, default: 1}
  budget: {type: float, default: 1.5}
root:
  sequence:
    memory: true
    children:
      - locate_tag: {tag: "{n}", estimate: "{e}"}
      - typed: {count: "{e}"}
      - retry: {attempts: "{budget}", child: {record: {value: 1}}}
      - repeat: {count: "{e}", child: {record: {value: 1}}}
"""
    assert problems(write_tree, registry, text) == [
        (9, 27, "parameter 'n' is int but port 'locate_tag.tag' expects str"),
        (10, 24, "'{e}' (written at line 9) is str but port 'typed.count' expects int"),
        (11, 27, "parameter 'budget' is float but 'retry.attempts' expects int"),
        (
            12,
            25,
            "'repeat.count' is fixed when the tree is built: it takes a literal or a tree parameter, "
            "and '{e}' is not a parameter of this tree",
        ),
    ]


def test_parameter_problems(write_tree, registry) -> None:
    text = """tree: t
parameters:
  a: {type: integr, default: 3}
  b: {type: int, default: three}
  c: {type: str, dflt: x}
  d: 5
root:
  record: {value: 1}
"""
    assert problems(write_tree, registry, text) == [
        (
            3,
            13,
            "parameter 'a': unknown type 'integr'; did you mean 'int'? (types: str, int, float, bool, list, dict, any)",
        ),
        (4, 27, "parameter 'b' default: expected int, got str 'three'"),
        (5, 18, "parameter 'c' has no 'dflt'; did you mean 'default'? (valid: type, default, doc)"),
        (6, 6, "parameter 'd' must be a mapping {type, default, doc}"),
    ]


def test_builtin_node_parameter_problems(write_tree, registry) -> None:
    text = """tree: t
root:
  parallel:
    policy: success_on_most
    children:
      - retry: {attempts: 0, child: {record: {value: 1}}}
      - timeout: {seconds: -1, child: {record: {value: 1}}}
      - repeat: {count: 2, child: {record: {value: 1}}, times: 3}
      - condition: {key: "{x}", equals: 1, less: 2}
      - condition: {key: x}
      - for_each: {items: "{ts}", as: 3, child: {record: {value: 1}}}
      - list_targets: {targets: "{ts}"}
      - sequence: {memory: "{flag}", children: [{record: {value: 1}}]}
"""
    found = problems(write_tree, registry, text)
    assert found == [
        (4, 13, "'parallel.policy': expected one of 'success_on_all' | 'success_on_one', got 'success_on_most'"),
        (6, 27, "'retry.attempts' must be >= 1, got 0"),
        (7, 28, "'timeout.seconds' must be > 0, got -1.0"),
        (8, 57, "'repeat' has no 'times' (valid: count, name, child)"),
        (9, 9, "'condition' takes one comparison, got ['equals', 'less']"),
        (
            9,
            26,
            "'{x}' ('condition.key') is not provided by anything: not a parameter of this tree, "
            "not written by an output port or subtree, not a for_each variable",
        ),
        (10, 26, "'condition.key' must be a {key}, got 'x'"),
        (11, 39, "'for_each.as' must be a key name (an identifier), got 3"),
        (13, 28, "'sequence.memory': a {key} is not allowed here"),
    ]


def test_for_each_variable_may_not_shadow_a_parameter(write_tree, registry) -> None:
    text = (
        "tree: t\nparameters:\n  x: {type: int, default: 1}\n"
        "root:\n  for_each: {items: [1], as: x, child: {record: {value: 1}}}\n"
    )
    assert problems(write_tree, registry, text) == [
        (5, 30, "'for_each.as: x' shadows a tree parameter; pick another name")
    ]


def test_load_tree_raises_with_every_problem_sorted(write_tree, registry) -> None:
    path = write_tree(
        "tree: t\nroot:\n  sequence:\n    memory: true\n    children:\n      - nope: {}\n      - record: {}\n"
    )
    with pytest.raises(InputError) as info:
        load_tree(path, registry)
    assert str(info.value).splitlines() == [
        f"{path}:6:9: unknown node type 'nope'",
        f"{path}:7:9: skill 'record' needs port 'value' (any: what to record)",
    ]


def test_set_values_are_parsed_by_declared_type(write_tree, registry) -> None:
    path = write_tree(
        "tree: t\nparameters:\n  n: {type: int, default: 1}\n  f: {type: bool, default: false}\n"
        "  xs: {type: list, default: []}\n  s: {type: str, default: ''}\nroot:\n  record: {value: 1}\n"
    )
    document = load_tree(path, registry)
    values = resolve_parameters(document, parse_assignments(["n=4", "f=yes", "xs=[1, 2]", "s=7"]), from_text=True)
    assert values == {"n": 4, "f": True, "xs": [1, 2], "s": "7"}
    with pytest.raises(InputError) as info:
        resolve_parameters(document, parse_assignments(["n=four", "m=1", "xs=3"]), from_text=True)
    assert [p.message for p in info.value.problems] == [
        "unknown parameter 'm' (parameters: n, f, xs, s)",
        "parameter 'n' = 'four': invalid literal for int() with base 10: 'four'",
        "parameter 'xs' = '3': expected list, got int 3",
    ]
    with pytest.raises(InputError, match="expected key=value"):
        parse_assignments(["novalue"])


def test_required_parameters_need_a_value(write_tree, registry) -> None:
    document = load_tree(
        write_tree("tree: t\nparameters:\n  tag: {type: str}\nroot:\n  record: {value: '{tag}'}\n"), registry
    )
    with pytest.raises(InputError, match="parameter 'tag' has no default: give it with --set"):
        resolve_parameters(document)
    assert resolve_parameters(document, {"tag": "x"}) == {"tag": "x"}

"""Subtrees: own namespace, explicit remapping both ways, relative includes, cycles; for_each over subtrees."""

from __future__ import annotations

import py_trees
import pytest
from fakes import ClockWorld

from rfgrasp_bt.errors import InputError
from rfgrasp_bt.runtime import run_tree
from rfgrasp_bt.tree import build_tree, load_tree


def test_subtree_reads_remapped_inputs_and_writes_remapped_outputs(data_dir, registry) -> None:
    world = ClockWorld()
    result = run_tree(load_tree(data_dir / "examples" / "sort_all.yaml", registry), world)
    assert result.status == "SUCCESS"
    assert world.records == [
        ("picked", "estimate-of-t0"),
        ("picked", "estimate-of-t1"),
        ("last", "estimate-of-t1"),
    ]
    # flaky fails its first run only (it is one node, shared by both iterations): 2 runs, then 1
    assert result.metrics["flaky_runs"] == 3


def test_subtree_keys_live_in_their_own_namespace(data_dir, registry) -> None:
    run_tree(load_tree(data_dir / "examples" / "sort_all.yaml", registry), ClockWorld())
    storage = py_trees.blackboard.Blackboard.storage
    assert storage["/pick/estimate"] == "estimate-of-t1"
    assert "/estimate" not in storage
    # remapped parameters are the caller's entries, not copies
    assert "/pick/target" not in storage and "/pick/picked" not in storage
    assert storage["/last_picked"] == "estimate-of-t1"
    # literal `with:` values and defaults start in the subtree's namespace
    assert storage["/pick/attempts"] == 3


def test_two_instances_of_one_subtree_get_separate_namespaces(write_tree, registry) -> None:
    write_tree(
        "tree: leaf\nparameters:\n  tag: {type: str}\nroot:\n  locate_tag: {tag: '{tag}', estimate: '{e}'}\n",
        "lib/leaf.yaml",
    )
    main = write_tree(
        """tree: main
root:
  sequence:
    memory: true
    children:
      - subtree: {file: lib/leaf.yaml, with: {tag: a}}
      - subtree: {file: lib/leaf.yaml, with: {tag: b}}
"""
    )
    run_tree(load_tree(main, registry), ClockWorld())
    storage = py_trees.blackboard.Blackboard.storage
    assert storage["/leaf/e"] == "estimate-of-a"
    assert storage["/leaf_2/e"] == "estimate-of-b"


def test_subtree_paths_resolve_from_the_including_file(write_tree, registry) -> None:
    write_tree("tree: inner\nroot:\n  record: {value: inner}\n", "a/b/inner.yaml")
    write_tree("tree: middle\nroot:\n  subtree: {file: b/inner.yaml}\n", "a/middle.yaml")
    main = write_tree("tree: main\nroot:\n  subtree: {file: a/middle.yaml}\n")
    world = ClockWorld()
    assert run_tree(load_tree(main, registry), world).status == "SUCCESS"
    assert world.records == [("value", "inner")]


def test_decorator_parameters_follow_remapped_tree_parameters(write_tree, registry) -> None:
    write_tree(
        "tree: inner\nparameters:\n  n: {type: int}\nroot:\n"
        "  retry: {attempts: '{n}', child: {flaky: {failures: 2}}}\n",
        "inner.yaml",
    )
    main = write_tree(
        "tree: main\nparameters:\n  tries: {type: int, default: 3}\nroot:\n"
        "  subtree: {file: inner.yaml, with: {n: '{tries}'}}\n"
    )
    document = load_tree(main, registry)
    assert run_tree(document, ClockWorld()).status == "SUCCESS"
    assert run_tree(document, ClockWorld(), parameters={"tries": 2}).status == "FAILURE"


def test_decorator_parameter_remapped_to_a_runtime_value_is_rejected_when_built(write_tree, registry) -> None:
    write_tree(
        "tree: inner\nparameters:\n  n: {type: any}\nroot:\n"
        "  retry: {attempts: '{n}', child: {flaky: {failures: 0}}}\n",
        "inner.yaml",
    )
    main = write_tree(
        "tree: main\nroot:\n  sequence:\n    memory: true\n    children:\n"
        "      - list_targets: {targets: '{ts}'}\n"
        "      - subtree: {file: inner.yaml, with: {n: '{ts}'}}\n"
    )
    with pytest.raises(InputError, match="only written while the tree runs"):
        build_tree(load_tree(main, registry))


def test_include_cycles_are_reported_at_the_include(write_tree, registry) -> None:
    main = write_tree("tree: a\nroot:\n  subtree: {file: b.yaml}\n", "a.yaml")
    write_tree(
        "tree: b\nroot:\n  sequence:\n    memory: true\n    children:\n      - subtree: {file: a.yaml}\n", "b.yaml"
    )
    with pytest.raises(InputError) as info:
        load_tree(main, registry)
    (problem,) = info.value.problems
    assert problem.path.endswith("b.yaml") and (problem.line, problem.col) == (6, 25)
    assert problem.message == "include cycle: a.yaml -> b.yaml -> a.yaml"


def test_subtree_binding_problems_point_at_the_caller(write_tree, registry) -> None:
    write_tree(
        "tree: inner\nparameters:\n  tag: {type: str}\n  n: {type: int, default: 1}\n"
        "root:\n  record: {value: '{tag}'}\n",
        "inner.yaml",
    )
    main = write_tree(
        """tree: main
root:
  sequence:
    memory: true
    children:
      - subtree: {file: inner.yaml, with: {tga: x}}
      - subtree: {file: inner.yaml, with: {tag: x, n: many}}
      - subtree: {file: missing.yaml}
"""
    )
    with pytest.raises(InputError) as info:
        load_tree(main, registry)
    found = [(p.line, p.col, p.message) for p in info.value.problems]
    assert found == [
        (6, 9, "subtree 'inner' needs parameter 'tag'"),
        (6, 44, "subtree 'inner' has no parameter 'tga'; did you mean 'tag'? (parameters: tag, n)"),
        (7, 55, "subtree parameter 'n': expected int, got str 'many'"),
        (8, 25, "subtree file 'missing.yaml' not found".replace("missing.yaml", str(main.parent / "missing.yaml"))),
    ]

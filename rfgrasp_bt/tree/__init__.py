"""The YAML tree language: load and validate tree files, build them into py_trees trees.

See docs/tree-format.md for the language reference.
"""

from .build import BuiltTree, build_tree, parse_assignments, resolve_parameters
from .loader import load_tree, validate_tree
from .nodes import BUILTIN_NODES
from .spec import NodeSpec, ParameterSpec, Ref, TreeDocument

__all__ = [
    "BUILTIN_NODES",
    "BuiltTree",
    "NodeSpec",
    "ParameterSpec",
    "Ref",
    "TreeDocument",
    "build_tree",
    "load_tree",
    "parse_assignments",
    "resolve_parameters",
    "validate_tree",
]

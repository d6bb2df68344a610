"""Lazy package exports (PEP 562), so importing a light submodule does not import its heavy siblings.

``rfgrasp_bt.grasping`` re-exports names from modules that import torch, ``rfgrasp_bt.planning`` from
modules that import casadi and scipy. A plain ``from .network import ...`` in the package's
``__init__`` would make every ``import rfgrasp_bt.grasping.primitive`` (a few lines of numpy) pay for
torch. With :func:`lazy_exports` each name is imported on first use instead.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: dict[str, list[str]]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for a package exporting ``{submodule: [names]}``."""
    where = {name: module for module, names in exports.items() for name in names}

    def __getattr__(name: str) -> Any:  # noqa: N807 - the module hook's name
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{module}"), name)

    def __dir__() -> list[str]:  # noqa: N807 - the module hook's name
        return sorted(where)

    return __getattr__, __dir__

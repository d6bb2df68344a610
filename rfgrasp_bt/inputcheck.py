"""One checker for user YAML (trees, scenarios, evaluation suites) and one way of saying what is wrong.

Every loader collects all its problems as ``path:line:col: what is wrong`` (:class:`~.errors.Problem`),
names the valid choices, and suggests the closest ones with :func:`did_you_mean` (one cutoff for all).
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Collection
from typing import Any

from .errors import Problem
from .yamlpos import LocatedDict, location_of

__all__ = [
    "SUGGESTION_CUTOFF",
    "did_you_mean",
    "valid_choices",
    "unknown_key_message",
    "unknown_choice_message",
    "Checker",
]

#: How alike (difflib's ratio) a valid name must be to a wrong one to be suggested.
SUGGESTION_CUTOFF = 0.6


def did_you_mean(name: str, choices: Collection[str], show: Callable[[str], str] = repr) -> str:
    """``"; did you mean 'a', 'b'?"`` for the (up to three) choices closest to ``name``, or ``""``."""
    close = difflib.get_close_matches(str(name), sorted(set(choices)), n=3, cutoff=SUGGESTION_CUTOFF)
    return f"; did you mean {', '.join(show(c) for c in close)}?" if close else ""


def valid_choices(choices: Collection[str]) -> str:
    """The choices as a message lists them: in the given order, or sorted when they have none (a set)."""
    ordered = sorted(choices) if isinstance(choices, set | frozenset) else list(choices)
    return ", ".join(str(c) for c in ordered) or "none"


class Checker:
    """Collects located problems of one YAML source instead of stopping at the first."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.problems: list[Problem] = []

    def error(self, container: Any, key: Any, message: str) -> None:
        """A problem with the value at ``container[key]``."""
        line, col = location_of(container, key)
        self.problems.append(Problem(self.source, line, col, message))

    def error_at_key(self, container: Any, key: Any, message: str) -> None:
        """A problem with the key itself (an unknown or misspelt name)."""
        if isinstance(container, LocatedDict):
            line, col = container.where_key(key)
            self.problems.append(Problem(self.source, line, col, message))
        else:
            self.error(container, key, message)

    def error_at(self, node: Any, message: str) -> None:
        """A problem with a whole mapping or list (where it starts)."""
        line, col = getattr(node, "loc", (1, 1))
        self.problems.append(Problem(self.source, line, col, message))

    def unknown_keys(self, mapping: Any, allowed: Collection[str], what: str) -> list[Any]:
        """Report every key of ``mapping`` not in ``allowed``; the unknown keys."""
        unknown = [key for key in mapping if key not in allowed]
        for key in unknown:
            self.error_at_key(mapping, key, unknown_key_message(what, key, allowed))
        return unknown

    def unknown_choice(self, container: Any, key: Any, what: str, choices: Collection[str]) -> None:
        """Report ``container[key]`` as not one of ``choices``."""
        value = container[key]
        self.error(container, key, unknown_choice_message(what, value, choices))


def unknown_key_message(what: str, key: Any, allowed: Collection[str], otherwise: str = "") -> str:
    """How every loader words a key that does not belong: ``<what> has no 'k'; did you mean ...? (valid: ...)``.

    ``otherwise``: a hint (``"; ..."``) given when no valid key is close.
    """
    hint = did_you_mean(str(key), allowed) or otherwise
    return f"{what} has no '{key}'{hint} (valid: {valid_choices(allowed)})"


def unknown_choice_message(what: str, value: Any, choices: Collection[str]) -> str:
    """How every loader words a value not among the choices: ``unknown <what> 'v'; did you mean ...? (valid: ...)``."""
    return f"unknown {what} {value!r}{did_you_mean(str(value), choices)} (valid: {valid_choices(choices)})"

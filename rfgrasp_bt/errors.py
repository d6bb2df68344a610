"""Bad input, reported the way compilers do: ``path:line:col: what is wrong``.

Every loader (trees, scenarios, evaluation suites) collects *all* the problems it finds into one
:class:`InputError`; the CLI prints them one per line and exits with code 2, without a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Problem", "InputError", "EXIT_BAD_INPUT"]

EXIT_BAD_INPUT = 2


@dataclass(frozen=True)
class Problem:
    path: str
    line: int  # 1-based
    col: int  # 1-based
    message: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col}: {self.message}"


class InputError(Exception):
    """One or more problems with a user-supplied file or argument."""

    def __init__(self, problems: list[Problem] | Problem | str) -> None:
        if isinstance(problems, str):
            problems = [Problem("<input>", 1, 1, problems)]
        elif isinstance(problems, Problem):
            problems = [problems]
        self.problems: list[Problem] = sorted(problems, key=lambda p: (p.path, p.line, p.col))
        super().__init__("\n".join(str(p) for p in self.problems))

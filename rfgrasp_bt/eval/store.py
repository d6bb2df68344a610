"""The result store: ``results.jsonl``, one JSON line per finished trial, appended and flushed as it ends.

A sweep killed at any moment loses at most the line being written: on reopening, a torn last line is
cut off (the file is rewritten atomically without it) and its trial simply runs again. A line in the
middle that does not parse is bad input, reported as ``path:line:col``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import IO

from ..errors import InputError, Problem
from .spec import TrialResult

__all__ = ["ResultStore", "atomic_write_bytes", "atomic_write_text"]


def atomic_write_text(path: Path, text: str) -> None:
    """Write via a temporary file and ``os.replace``, so readers never see half a file."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """:func:`atomic_write_text` for bytes (a trial's log or recording, sent back by its worker)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class ResultStore:
    """Append-only JSONL of :class:`TrialResult`, keyed by trial id (the first result of an id wins)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._results: dict[str, TrialResult] = {}
        self._fh: IO[str] | None = None
        self._load()

    def _load(self) -> None:
        if not self.path.exists():
            return
        text = self.path.read_text(encoding="utf-8")
        lines = text.split("\n")
        unterminated = not text.endswith("\n") and text != ""
        kept: list[str] = []
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            try:
                result = TrialResult.from_dict(json.loads(line))
            except (json.JSONDecodeError, TypeError, AttributeError) as exc:
                if unterminated and number == len(lines):
                    break  # torn by a kill mid-write: this trial runs again
                raise InputError(Problem(str(self.path), number, 1, f"not a trial result line: {exc}")) from None
            self._results.setdefault(result.trial_id, result)
            kept.append(line)
        if unterminated:
            atomic_write_text(self.path, "".join(f"{line}\n" for line in kept))

    def __contains__(self, trial_id: str) -> bool:
        return trial_id in self._results

    def __len__(self) -> int:
        return len(self._results)

    def results(self) -> dict[str, TrialResult]:
        return dict(self._results)

    def append(self, result: TrialResult) -> None:
        """Store one result durably (flush + fsync) before the next trial is counted as done."""
        if result.trial_id in self._results:
            return
        if self._fh is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open across appends
        self._fh.write(json.dumps(result.to_dict(), sort_keys=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._results[result.trial_id] = result

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

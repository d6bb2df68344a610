"""Evaluation harness: systems x scenarios x seeds, on local processes or Ray, to JSONL, tables and plots.

See docs/evaluation.md. The pieces: :mod:`.suite` (YAML suites into :class:`TrialSpec` lists),
:mod:`.trial` (one trial, a pure seeded function), :mod:`.executors` (local processes, Ray),
:mod:`.store` (results.jsonl), :mod:`.summary` (Markdown), :mod:`.figure` (PNG), :mod:`.paper`
(the paper's figures), :mod:`.bench` (a sweep) and :mod:`.cli` (``rfgrasp bench``).
"""

from .bench import BenchOutcome, run_suite
from .executors import LocalExecutor, RayExecutor, make_executor
from .spec import TrialResult, TrialSpec
from .store import ResultStore
from .suite import Suite, builtin_suites, load_suite
from .trial import run_trial

__all__ = [
    "BenchOutcome",
    "LocalExecutor",
    "RayExecutor",
    "ResultStore",
    "Suite",
    "TrialResult",
    "TrialSpec",
    "builtin_suites",
    "load_suite",
    "make_executor",
    "run_suite",
    "run_trial",
]

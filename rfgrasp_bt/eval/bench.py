"""A sweep: expand a suite, skip what is already stored, run the rest, then write the tables.

Output folder layout: ``results.jsonl`` (one line per finished trial, appended as each ends),
``summary.md`` (Markdown tables), ``distance.png`` (figure), ``manifest.json`` (what ran, when, on which
commit), ``logs/*.log`` (each trial's stdout and stderr) and, with ``record``, ``recordings/*.rrd``.
The summary and figure are written even when the sweep is interrupted, from whatever has finished.
"""

from __future__ import annotations

import datetime as dt
import json
import subprocess
import uuid
from dataclasses import dataclass, replace
from importlib import metadata
from pathlib import Path

from tqdm import tqdm

from ..errors import InputError, Problem
from .executors import Executor
from .figure import plot_distance
from .spec import TrialSpec
from .store import ResultStore, atomic_write_text
from .suite import Suite, project_path
from .summary import render_summary

__all__ = ["BenchOutcome", "run_suite", "write_reports", "git_commit"]


@dataclass(frozen=True)
class BenchOutcome:
    out_dir: Path
    total: int
    skipped: int
    ran: int
    completed: int

    @property
    def results_path(self) -> Path:
        return self.out_dir / "results.jsonl"

    @property
    def summary_path(self) -> Path:
        return self.out_dir / "summary.md"

    @property
    def figure_path(self) -> Path:
        return self.out_dir / "distance.png"


def git_commit() -> str:
    """The commit of the checkout this package runs from (``-dirty`` when it has changes); for an
    installed copy (not tracked by git) the package version, ``rfgrasp-bt X``."""
    package = Path(__file__).resolve().parents[1]

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=package, capture_output=True, text=True, check=True).stdout.strip()

    try:
        git("ls-files", "--error-unmatch", "__init__.py")
        head = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.CalledProcessError):
        try:
            return f"rfgrasp-bt {metadata.version('rfgrasp-bt')}"
        except metadata.PackageNotFoundError:
            return "unknown"
    return head + ("-dirty" if dirty else "")


def run_suite(
    suite: Suite,
    out_dir: str | Path,
    executor: Executor,
    *,
    seeds: int | None = None,
    filters: list[tuple[str, str]] | None = None,
    resume: bool = False,
    record: bool = False,
    progress: bool = True,
    command: str | None = None,
    realtime: bool = False,
) -> BenchOutcome:
    """Run every trial of ``suite`` not yet in ``out_dir/results.jsonl`` and write the reports.

    Without ``resume`` an output folder that already holds results is refused, so two sweeps are
    never mixed by accident. ``realtime``: every tree trial runs in real time (``TrialSpec.realtime``).
    """
    out = Path(out_dir)
    specs = suite.trials(seeds, filters)
    if realtime:
        specs = [replace(spec, realtime=True) if spec.kind == "tree" else spec for spec in specs]
    if not specs:
        raise InputError(Problem(suite.source, 1, 1, "no trials to run (check --filter and --seeds)"))
    results_path = out / "results.jsonl"
    if results_path.exists() and results_path.stat().st_size > 0 and not resume:
        raise InputError(
            Problem(
                str(results_path), 1, 1, "results exist already: pass --resume to continue, or choose another --out"
            )
        )
    _check_trees(specs)
    out.mkdir(parents=True, exist_ok=True)
    started = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    session = uuid.uuid4().hex[:12]
    with ResultStore(results_path) as store:
        todo = [s for s in specs if s.trial_id not in store]
        skipped = len(specs) - len(todo)
        ran = 0
        bar = tqdm(total=len(specs), initial=skipped, unit="trial", desc=suite.name, disable=not progress, smoothing=0)
        try:
            for result in executor.run(todo, str(out), record):
                if result.status == "INTERRUPTED":
                    continue  # cut short by Ctrl-C in its worker: not finished, so it runs again on --resume
                store.append(result)
                ran += 1
                bar.update(1)
                bar.set_postfix_str(f"last {result.spec['system']}/{result.spec['scenario_name']}: {result.status}")
        finally:
            bar.close()
            executor.close()
            write_reports(suite, specs, store, out, command=command, started=started, session=session)
        completed = sum(store.results()[s.trial_id].completed for s in specs if s.trial_id in store)
    return BenchOutcome(out, len(specs), skipped, ran, completed)


def _check_trees(specs: list[TrialSpec]) -> None:
    """Load every tree once up front, so a broken tree is bad input here, not an error in every trial."""
    trees = sorted({s.tree for s in specs if s.kind == "tree" and s.tree is not None})
    if not trees:
        return
    from ..tree import load_tree

    problems: list[Problem] = []
    for tree in trees:
        try:
            load_tree(project_path(tree))
        except InputError as exc:
            problems += exc.problems
    if problems:
        raise InputError(problems)


def write_reports(
    suite: Suite,
    specs: list[TrialSpec],
    store: ResultStore,
    out: Path,
    *,
    command: str | None = None,
    started: str | None = None,
    session: str | None = None,
) -> None:
    """Summary, figure and manifest from the stored results of ``specs``.

    The manifest keeps one entry per session (a first run and each ``--resume``), so a table built
    from results of different commits says so.
    """
    results = store.results()
    commit = git_commit()
    finished = [s for s in specs if s.trial_id in results]
    sessions = _previous_sessions(out / "manifest.json")
    if session is None or not sessions or sessions[-1].get("id") != session:
        sessions.append({"id": session, "started": started, "commit": commit, "command": command})
    commits = list(dict.fromkeys(str(session.get("commit")) for session in sessions))

    preamble = [f"Suite `{suite.name}` ({suite.source}). {suite.description}".rstrip(), ""]
    if command:
        preamble.append(f"Command: `{command}`")
    preamble += [f"Started: {sessions[0].get('started') or '?'}; commit: `{commit}`.", ""]
    if len(commits) > 1:
        preamble += [f"Note: these results were run in {len(sessions)} sessions on commits {', '.join(commits)}.", ""]
    atomic_write_text(out / "summary.md", render_summary(specs, results, f"rfgrasp bench: {suite.name}", preamble))
    if finished:
        plot_distance(finished, results, out / "distance.png", f"Travelled distance: {suite.name}")
    manifest = {
        "suite": suite.name,
        "source": suite.source,
        "sessions": sessions,
        "trials": [s.trial_id for s in specs],
        "finished": len(finished),
    }
    atomic_write_text(out / "manifest.json", json.dumps(manifest, indent=2) + "\n")


def _previous_sessions(path: Path) -> list[dict[str, object]]:
    try:
        sessions = json.loads(path.read_text(encoding="utf-8")).get("sessions", [])
    except (OSError, ValueError, AttributeError):
        return []
    return [s for s in sessions if isinstance(s, dict)]

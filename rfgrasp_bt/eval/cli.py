"""``rfgrasp bench``: run an evaluation suite and write its results, tables and figure.

The framework CLI registers :data:`bench` as a sub-command; ``python -m rfgrasp_bt.eval.cli`` runs it
on its own. Exit codes: 0 when the sweep ran to the end (whatever the trials' outcomes), 2 on bad input
(a malformed suite, a bad filter, an output folder with results but no ``--resume``), 1 when trials
were lost to dying Ray workers past every retry, 130 when interrupted (the finished trials are
stored: rerun with ``--resume``).
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

import click

from ..errors import EXIT_BAD_INPUT, InputError
from .bench import run_suite
from .executors import TrialsLost, make_executor
from .suite import load_suite, parse_filters

__all__ = ["bench", "main"]


@click.command("bench")
@click.argument("suite")
@click.option("--workers", "-j", type=click.IntRange(min=1), default=1, show_default=True, help="Parallel trials.")
@click.option("--backend", type=click.Choice(["local", "ray"]), default="local", show_default=True)
@click.option("--ray-address", default=None, help="Join this Ray cluster instead of starting a local one.")
@click.option(
    "--ray-install-deps", is_flag=True, help="Have Ray install rfgrasp-bt's dependencies on the cluster's nodes."
)
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None, help="Default: runs/bench/SUITE.")
@click.option("--resume", is_flag=True, help="Skip trials already in OUT/results.jsonl.")
@click.option("--record", is_flag=True, help="Save a rerun recording per trial under OUT/recordings/.")
@click.option("--seeds", type=click.IntRange(min=1), default=None, help="Use seeds 0..K-1 instead of the suite's.")
@click.option(
    "--filter",
    "filters",
    multiple=True,
    help="Only matching trials: system=GLOB, scenario=GLOB, seed=GLOB or a GLOB over system/scenario/seed.",
)
@click.option(
    "--realtime",
    is_flag=True,
    help="Run each tree trial in real time: compute costs simulated time (wall-clock bound: use --workers 1).",
)
@click.option("--no-progress", is_flag=True, help="No progress bar.")
def bench(
    suite: str,
    workers: int,
    backend: str,
    ray_address: str | None,
    ray_install_deps: bool,
    out_dir: str | None,
    resume: bool,
    record: bool,
    seeds: int | None,
    filters: tuple[str, ...],
    realtime: bool,
    no_progress: bool,
) -> None:
    """Run SUITE (a built-in name: paper, generalized; or a suite YAML file).

    Writes OUT/results.jsonl (one line per finished trial), OUT/summary.md and OUT/distance.png.
    """
    try:
        parsed_filters = parse_filters(filters)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--filter") from None
    try:
        loaded = load_suite(suite)
        out = Path(out_dir) if out_dir else Path("runs") / "bench" / loaded.name
        executor = make_executor(backend, workers, ray_address, install_dependencies=ray_install_deps)
        command = _command_line(click.get_current_context())
        outcome = run_suite(
            loaded,
            out,
            executor,
            seeds=seeds,
            filters=parsed_filters,
            resume=resume,
            record=record,
            progress=not no_progress,
            command=command,
            realtime=realtime,
        )
    except InputError as exc:
        for problem in exc.problems:
            click.echo(str(problem), err=True)
        sys.exit(EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        click.echo("interrupted: finished trials are stored; rerun with --resume to continue", err=True)
        sys.exit(130)
    except TrialsLost as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(1)
    click.echo(
        f"{outcome.ran} trials run, {outcome.skipped} already stored, {outcome.completed}/{outcome.total} completed"
    )
    click.echo(f"results: {outcome.results_path}\nsummary: {outcome.summary_path}\nfigure:  {outcome.figure_path}")


def _command_line(ctx: click.Context) -> str:
    """The invocation, rebuilt from the parsed options (for the summary and manifest)."""
    words = ["rfgrasp", "bench", ctx.params["suite"]]
    for param in ctx.command.params:
        if not isinstance(param, click.Option) or param.name is None:
            continue
        value = ctx.params.get(param.name)
        if value in (None, False, ()) or value == param.default:
            continue
        flag = max(param.opts, key=len)
        if param.is_flag:
            words.append(flag)
        else:
            for item in value if isinstance(value, tuple) else (value,):
                words += [flag, str(item)]
    return shlex.join(words)


def main() -> None:
    bench(prog_name="rfgrasp bench")


if __name__ == "__main__":
    main()

"""The ``rfgrasp`` command line: run, validate and show trees, list skills, print the JSON Schema.

Exit codes: 0 SUCCESS; 1 FAILURE, a limit, or a run that could not start (a missing component);
2 bad input (tree files, ``--set`` values, usage), reported as ``path:line:col: message`` without a
traceback; 130 interrupted (Ctrl-C). Commands that other parts of the project own are imported
lazily, so a missing or broken module only breaks its own command.
"""

from __future__ import annotations

import sys

EXIT_INTERRUPTED = 130

try:  # Ctrl-C while the command is still importing is an interruption too, not a traceback
    import importlib
    import inspect
    import json
    from pathlib import Path
    from typing import Any

    import click

    from . import bundled, worlds
    from . import registry as _registry
    from .errors import EXIT_BAD_INPUT, InputError, Problem
    from .registry import RegistryError
    from .runtime import RunLimits, WorldUnavailable, run_tree
    from .schema import tree_schema
    from .tree import build_tree, load_tree, parse_assignments, resolve_parameters, validate_tree
    from .tree.render import render_document
    from .tree.typecheck import describe_type
    from .viz.logger import RerunLogger
except KeyboardInterrupt:
    sys.exit(EXIT_INTERRUPTED)

__all__ = ["main"]

#: command name -> "module:attribute" of a click command, imported on first use
LAZY_COMMANDS = {
    "show-scenario": "rfgrasp_bt.sim.cli:show_scenario",
    "train-grasp": "rfgrasp_bt.grasping.cli:train_grasp",
    "eval-grasp": "rfgrasp_bt.grasping.cli:eval_grasp",
    "bench": "rfgrasp_bt.eval.cli:bench",
    "export-xml": "rfgrasp_bt.tree.xml_cli:export_xml_command",
    "import-xml": "rfgrasp_bt.tree.xml_cli:import_xml_command",
    "nodes-model": "rfgrasp_bt.tree.xml_cli:nodes_model_command",
    "hand-eye": "rfgrasp_bt.hw.handeye:hand_eye_command",
}
#: what ``rfgrasp --help`` says about them, so listing commands imports none of them
LAZY_HELP = {
    "show-scenario": "Render a scenario file (picture or rerun recording).",
    "train-grasp": "Train the grasping DQN (RF attention or the colour baseline).",
    "eval-grasp": "Grasp success of a grasp policy on held-out simulated scenes.",
    "bench": "Run an evaluation suite: trees x scenarios x seeds.",
    "export-xml": "Write a tree as BehaviorTree.CPP v4 XML (Groot2).",
    "import-xml": "Turn BehaviorTree.CPP v4 XML into tree files.",
    "nodes-model": "Write the TreeNodesModel of every skill (Groot2's palette).",
    "hand-eye": "Hand-eye calibration of the wrist camera (prints the cell file's block).",
}


class _Group(click.Group):
    """A group with lazily imported commands that turns bad input into exit code 2 and clean messages."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted([*super().list_commands(ctx), *LAZY_COMMANDS])

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in LAZY_COMMANDS:
            return super().get_command(ctx, cmd_name)
        module_name, _, attribute = LAZY_COMMANDS[cmd_name].partition(":")
        try:
            command = getattr(importlib.import_module(module_name), attribute)
        except Exception as exc:  # any import failure must stay inside its own command
            return _unavailable(cmd_name, f"{module_name}:{attribute} cannot be loaded ({type(exc).__name__}: {exc})")
        if not isinstance(command, click.Command):
            return _unavailable(cmd_name, f"{module_name}:{attribute} is not a click command")
        return command

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        names = self.list_commands(ctx)
        limit = formatter.width - 6 - max(len(name) for name in names)
        rows = []
        for name in names:
            if name in LAZY_COMMANDS:
                rows.append((name, LAZY_HELP.get(name, "")))
            else:
                command = super().get_command(ctx, name)
                rows.append((name, command.get_short_help_str(limit) if command else ""))
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def make_context(self, *args: Any, **kwargs: Any) -> click.Context:
        try:
            return super().make_context(*args, **kwargs)
        except KeyboardInterrupt:
            sys.exit(EXIT_INTERRUPTED)

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:  # while loading skills or trees; run_tree reports its own
            click.echo("interrupted", err=True)
            ctx.exit(EXIT_INTERRUPTED)
        except InputError as exc:
            for problem in exc.problems:
                click.echo(str(problem), err=True)
            ctx.exit(EXIT_BAD_INPUT)
        except RegistryError as exc:
            click.echo(f"error: {exc}", err=True)
            ctx.exit(EXIT_BAD_INPUT)


def _unavailable(name: str, reason: str) -> click.Command:
    def callback(**_: Any) -> None:
        raise click.ClickException(f"'rfgrasp {name}' is unavailable: {reason}")

    return click.Command(
        name,
        callback=callback,
        help=f"(unavailable: {reason})",
        short_help="(unavailable)",
        context_settings={"ignore_unknown_options": True, "allow_extra_args": True},
    )


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
def main() -> None:
    """rfgrasp-bt: RF-visual mechanical search (RF-Grasp) as YAML behaviour trees."""


def _registry_now() -> _registry.SkillRegistry:
    return _registry.default_registry()


@main.command()
@click.argument("tree", type=click.Path(path_type=Path, dir_okay=False))
@click.option(
    "--scenario", type=click.Path(path_type=Path, dir_okay=False), help="World: a file or a bundled scenario's name."
)
@click.option("--seed", type=int, default=0, show_default=True, help="Scenario and sensor-noise seed.")
@click.option("--set", "assignments", multiple=True, metavar="KEY=VALUE", help="Override a tree parameter.")
@click.option(
    "--rerun",
    "rerun_target",
    metavar="FILE.rrd|spawn|connect|URL",
    help="Record to a file, start a viewer, or stream to a running one (connect, or rerun+http://HOST:PORT/proxy).",
)
@click.option("--trace", is_flag=True, help="Print the tree with its statuses whenever a status changes.")
@click.option("--max-ticks", type=click.IntRange(min=1), default=RunLimits.max_ticks, show_default=True)
@click.option("--max-sim-time", type=click.FloatRange(min=0, min_open=True), help="Simulated seconds.")
@click.option("--max-wall-time", type=click.FloatRange(min=0, min_open=True), help="Wall-clock seconds.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of the summary.")
@click.option("--debug", is_flag=True, help="Show the traceback of an unexpected error.")
@click.option("--world", "world_name", default="sim", show_default=True, help="World plugin: sim, ur, or a package's.")
@click.option("--config", type=click.Path(path_type=Path, dir_okay=False), help="Cell file of a hardware world.")
@click.option("--dry-run", is_flag=True, help="Hardware: connect, read state, plan and log; send no motion.")
@click.option("--realtime", is_flag=True, help="Tick at the world's rate in wall-clock time (hardware always does).")
def run(
    tree: Path,
    scenario: Path | None,
    seed: int,
    assignments: tuple[str, ...],
    rerun_target: str | None,
    trace: bool,
    max_ticks: int,
    max_sim_time: float | None,
    max_wall_time: float | None,
    as_json: bool,
    debug: bool,
    world_name: str,
    config: Path | None,
    dry_run: bool,
    realtime: bool,
) -> None:
    """Run TREE (a file or a bundled tree's name) on a scenario until SUCCESS, FAILURE or a limit.

    ``--world ur --config CELL.yaml`` runs it on a real cell instead (``docs/hardware.md``).

    A skill that raises is its node's FAILURE (the tree may recover); an error outside the skills
    (building the world, say) ends the run with one line on stderr and exit code 1 (``--debug``: the
    traceback).
    """
    tree = bundled.argument(tree, "tree")
    document = load_tree(tree, _registry_now())
    parameters = resolve_parameters(document, parse_assignments(assignments), from_text=True)
    built = build_tree(document, parameters)
    plugin = _world_plugin(world_name, config, dry_run)
    scenario_path = scenario or document.scenario_path()
    if not plugin.needs_scenario:
        scenario_path = None
    elif scenario_path is None:
        raise InputError(Problem(str(tree), 1, 1, "the tree names no default 'scenario:': give --scenario FILE"))
    if scenario_path is not None and scenario is None and not scenario_path.exists():
        where = document.scenario_source
        folders = ", ".join(str(folder) for folder in document.scenario_folders())
        message = f"scenario '{document.scenario}' not found; looked in {folders}"
        raise InputError(Problem(str(tree), where.line if where else 1, where.col if where else 1, message))
    from .viz.blueprint import default_blueprint
    from .viz.trace import StatusTrace

    try:
        logger = RerunLogger.from_option(rerun_target, default_blueprint())
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="'--rerun'") from None
    world = None
    try:
        request = worlds.WorldRequest(scenario_path, seed, config, logger, dry_run)
        world = plugin.make(request)
        limits = RunLimits(max_ticks=max_ticks, max_sim_time=max_sim_time, max_wall_time=max_wall_time)
        on_tick = StatusTrace(sys.stdout) if trace else None
        if realtime or plugin.realtime:
            from .realtime import run_tree_realtime

            result = run_tree_realtime(built, world, limits=limits, logger=logger, on_tick=on_tick)
        else:
            result = run_tree(built, world, limits=limits, logger=logger, on_tick=on_tick)
    except WorldUnavailable as exc:
        raise click.ClickException(str(exc)) from None
    except KeyboardInterrupt:  # while the world was being made: run_tree handles its own
        click.echo(f"{document.name}: INTERRUPTED before the first tick", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except (InputError, click.ClickException):
        raise
    except Exception as exc:  # noqa: BLE001 - one line for the user; --debug shows the traceback
        if debug:
            raise
        click.echo(f"{document.name}: ERROR: {type(exc).__name__}: {exc} (--debug shows the traceback)", err=True)
        sys.exit(1)
    finally:
        if world is not None:
            world.close()
        logger.close()
    if as_json:
        data = {**result.to_dict(), "scenario": str(scenario_path), "seed": seed, "recording": rerun_target}
        data.update({"world": world_name, "config": None if config is None else str(config), "dry_run": dry_run})
        click.echo(json.dumps(data, sort_keys=True))
    else:
        click.echo(result.summary())
        if rerun_target and not RerunLogger.is_live(rerun_target):
            click.echo(f"  recording: {rerun_target}")
    codes = {"SUCCESS": 0, "INTERRUPTED": EXIT_INTERRUPTED}
    sys.exit(codes.get(result.status, 1))


def _world_plugin(name: str, config: Path | None, dry_run: bool) -> worlds.WorldPlugin:
    """The ``--world`` plugin, checked against ``--config`` and ``--dry-run`` (bad usage: exit 2)."""
    try:
        plugin = worlds.get_world(name)
    except worlds.UnknownWorld as exc:
        raise click.BadParameter(str(exc), param_hint="'--world'") from None
    if plugin.needs_config and config is None:
        raise click.BadParameter(f"the '{name}' world needs a cell file: --config CELL.yaml", param_hint="'--config'")
    if config is not None and not plugin.needs_config:
        raise click.BadParameter(f"the '{name}' world takes no cell file", param_hint="'--config'")
    if dry_run and not plugin.dry_run:
        raise click.BadParameter(f"the '{name}' world has no dry run", param_hint="'--dry-run'")
    return plugin


@main.command()
@click.argument("trees", nargs=-1, required=True, type=click.Path(path_type=Path, dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def validate(trees: tuple[Path, ...], as_json: bool) -> None:
    """Check tree files (or bundled trees by name); report every problem at once.

    Each problem is printed as path:line:col: message; the exit code is 2 if there is any.
    """
    registry = _registry_now()
    found = {str(path): bundled.resolve(str(path), "tree", (Path.cwd(),)) or path for path in trees}
    results = {shown: validate_tree(path, registry) for shown, path in found.items()}
    if as_json:
        data = {
            "ok": not any(results.values()),
            "files": {
                path: [{"line": p.line, "col": p.col, "path": p.path, "message": p.message} for p in problems]
                for path, problems in results.items()
            },
        }
        click.echo(json.dumps(data, sort_keys=True))
    else:
        for path, problems in results.items():
            if problems:
                for problem in problems:
                    click.echo(str(problem), err=True)
            else:
                click.echo(f"{path}: ok")
    if any(results.values()):
        sys.exit(EXIT_BAD_INPUT)


@main.command()
@click.argument("tree", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--set", "assignments", multiple=True, metavar="KEY=VALUE", help="Show with a parameter overridden.")
def show(tree: Path, assignments: tuple[str, ...]) -> None:
    """Print TREE (a file or a bundled tree's name) as text, with its parameters and bindings."""
    document = load_tree(bundled.argument(tree, "tree"), _registry_now())
    parameters = resolve_parameters(document, parse_assignments(assignments), from_text=True, require_all=False)
    click.echo(render_document(document, parameters))


@main.command()
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (name -> description).")
def skills(as_json: bool) -> None:
    """List the registered skills, their ports and docs."""
    registry = _registry_now()
    if as_json:
        data = {name: {**registry.get(name).describe(), "origin": registry.origin(name)} for name in registry}
        click.echo(json.dumps(data, sort_keys=True, default=repr))
        return
    if not len(registry):
        click.echo("no skills registered")
    for name in registry:
        cls = registry.get(name)
        doc = inspect.cleandoc(cls.__doc__ or "")
        click.echo(f"{name}  ({registry.origin(name)}){'  [check]' if cls.CONDITION else ''}")
        if doc:
            for line in doc.splitlines():
                click.echo(f"    {line}".rstrip())
        for port_name, port in cls.PORTS.items():
            if port.key:
                kind = f"{port.direction}, default {{{port.key}}}"
            elif port.direction == "output":
                kind = "output"
            else:
                kind = "input, required" if port.required else f"input, default {port.default!r}"
            click.echo(f"  {port_name}: {describe_type(port.type)} [{kind}]  {port.doc}".rstrip())
        click.echo("")


@main.command()
def schema() -> None:
    """Print the JSON Schema of tree files (for editors).

    Editors use it to complete node types and port names and to check literal types.
    """
    click.echo(json.dumps(tree_schema(_registry_now()), indent=2, default=repr))

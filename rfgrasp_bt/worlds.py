"""Worlds as plugins: what ``rfgrasp run --world NAME`` builds the interfaces from.

Like skills, worlds come from the project itself (``sim``: the pybullet cell of a scenario; ``ur``: a
real UR e-series cell described by a cell file, :mod:`rfgrasp_bt.hw.world`) and from third-party
packages declaring an entry point in the group ``rfgrasp_bt.worlds`` whose value is a
:class:`WorldPlugin`. A plugin is imported only when it is chosen, so a world whose vendor libraries
are missing breaks only itself.
"""

from __future__ import annotations

import importlib
import importlib.metadata
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .interfaces import World
from .viz.logger import NULL_LOGGER, RerunLogger

__all__ = ["ENTRY_POINT_GROUP", "WorldRequest", "WorldPlugin", "UnknownWorld", "world_names", "get_world", "SIM"]

ENTRY_POINT_GROUP = "rfgrasp_bt.worlds"


@dataclass(frozen=True)
class WorldRequest:
    """What the command line knows when it asks a plugin for a world."""

    scenario: Path | None = None
    seed: int = 0
    config: Path | None = None
    logger: RerunLogger = NULL_LOGGER
    dry_run: bool = False


@dataclass(frozen=True)
class WorldPlugin:
    """A named way to make a :class:`~rfgrasp_bt.interfaces.World`.

    ``needs_scenario``: it is built from the tree's scenario (the simulator); ``needs_config``: from
    a cell file (``--config``); ``realtime``: it moves on its own clock, so the runtime must tick it at
    a fixed wall-clock rate (hardware); ``dry_run``: it can run without moving anything.
    """

    make: Callable[[WorldRequest], World]
    doc: str
    needs_scenario: bool = False
    needs_config: bool = False
    realtime: bool = False
    dry_run: bool = False


class UnknownWorld(LookupError):
    """No world of that name (the message lists the valid ones)."""


def _sim(request: WorldRequest) -> World:
    from .runtime import make_world  # the CLI's, which tests replace

    assert request.scenario is not None
    return make_world(request.scenario, request.seed, request.logger)


def _ur(request: WorldRequest) -> World:
    from .hw.world import open_cell_world

    assert request.config is not None
    return open_cell_world(request.config, logger=request.logger, dry_run=request.dry_run)


SIM = WorldPlugin(_sim, "the pybullet work cell of a scenario (lock-step by default)", needs_scenario=True)
_BUILTIN = {
    "sim": SIM,
    "ur": WorldPlugin(
        _ur,
        "a UR e-series arm (ur-rtde), a RealSense camera and an LLRP reader, from a cell file "
        "(pip install 'rfgrasp-bt[hw]')",
        needs_config=True,
        realtime=True,
        dry_run=True,
    ),
}


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def world_names() -> list[str]:
    """Every world that ``--world`` accepts."""
    return sorted({*_BUILTIN, *_entry_points()})


def get_world(name: str) -> WorldPlugin:
    """The plugin called ``name``; :class:`UnknownWorld` (listing the choices) otherwise."""
    if name in _BUILTIN:
        return _BUILTIN[name]
    ep = _entry_points().get(name)
    if ep is None:
        raise UnknownWorld(f"unknown world '{name}' (choose from: {', '.join(world_names())})")
    try:
        plugin = ep.load()
    except Exception as exc:  # a broken plugin must say which one it is
        raise UnknownWorld(f"world entry point '{ep.name} = {ep.value}' failed to load: {exc}") from exc
    if not isinstance(plugin, WorldPlugin):
        raise UnknownWorld(f"world entry point '{ep.name} = {ep.value}' is not a rfgrasp_bt.worlds.WorldPlugin")
    return plugin

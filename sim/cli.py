"""``rfgrasp show-scenario FILE [--out scene.png|scene.rrd]``: look at a scenario without running a task.

A PNG shows the wrist camera's RGB and depth from the start pose next to a top-down overview with
the true tag positions and the reader's antennas; an ``.rrd`` records the scene, the start frame and
one RF estimate per tag (with its covariance ellipsoid) for the rerun viewer. Bad scenario files raise
:class:`~rfgrasp_bt.errors.InputError`, which the ``rfgrasp`` group prints as ``path:line:col`` and
turns into exit code 2.
"""

from __future__ import annotations

import os
from pathlib import Path

import click
import numpy as np

from rfgrasp_bt.errors import InputError, Problem
from rfgrasp_bt.viz.logger import NULL_LOGGER, RerunLogger

from .world import SimWorld, load_world

__all__ = ["show_scenario", "save_png"]


def _project(frame_K: np.ndarray, T_world_camera: np.ndarray, points: np.ndarray) -> np.ndarray:
    pc = (np.linalg.inv(T_world_camera) @ np.c_[points, np.ones(len(points))].T)[:3]
    uv = frame_K @ pc
    return (uv[:2] / uv[2]).T


def save_png(world: SimWorld, path: Path) -> None:
    """Wrist RGB, wrist depth and the overhead view with tags and antennas, written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = world.camera.capture()
    overhead = world.render_overhead(640, 480)
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    axes[0].imshow(frame.rgb)
    axes[0].set_title(f"wrist camera {frame.width}x{frame.height} (start pose)")
    depth = axes[1].imshow(np.where(frame.depth > 0, frame.depth, np.nan), cmap="viridis")
    fig.colorbar(depth, ax=axes[1], fraction=0.046, label="depth (m)")
    axes[1].set_title("wrist depth (blank = no return)")
    axes[2].imshow(overhead.rgb)
    tags = world.ground_truth.tag_positions()
    if tags:
        uv = _project(overhead.intrinsics, overhead.T_world_camera, np.array(list(tags.values())))
        axes[2].scatter(uv[:, 0], uv[:, 1], s=40, facecolors="none", edgecolors="magenta")
        for (u, v), epc in zip(uv, tags, strict=True):
            marker = " (target)" if epc in world.spec.targets else ""
            axes[2].annotate(
                epc + marker, (u, v), color="magenta", fontsize=7, xytext=(4, -4), textcoords="offset points"
            )
    axes[2].set_title(f"{world.spec.name}: overhead, true tag positions")
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.png")
    fig.savefig(tmp, dpi=90)
    plt.close(fig)
    os.replace(tmp, path)


@click.command("show-scenario")
@click.argument("scenario", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--out", "out", type=click.Path(dir_okay=False, path_type=Path), default=None, help="scene.png or scene.rrd"
)
@click.option("--seed", type=int, default=0, show_default=True)
def show_scenario(scenario: Path, out: Path | None, seed: int) -> None:
    """Render SCENARIO (a scenario YAML) to a PNG or a rerun recording."""
    out = out or Path(f"{scenario.stem}.png")
    if out.suffix not in (".png", ".rrd"):
        raise InputError(Problem("--out", 1, 1, f"output must end in .png or .rrd, got '{out.name}'"))
    out.parent.mkdir(parents=True, exist_ok=True)
    logger = RerunLogger.to_file(out) if out.suffix == ".rrd" else NULL_LOGGER
    try:
        with load_world(scenario, seed=seed, logger=logger) as world:
            if out.suffix == ".png":
                save_png(world, out)
            else:
                logger.set_time(0, 0.0)
                world.camera.capture()
                for info in world.rfid.inventory():
                    world.rfid.locate(info.epc)
            summary = (
                f"{world.spec.name}: {len(world.specs)} objects, {len(world.tag_objects)} tags, "
                f"{len(world.spec.occluders)} occluders, {len(world.spec.covers)} covers, {len(world.spec.bins)} bins"
            )
    finally:
        logger.close()
    click.echo(f"{summary} -> {out}")

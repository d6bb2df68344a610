"""The paper's travelled-distance figure for our results, with the paper's curves beside them (PNG).

Drawn with matplotlib's Agg backend (no display needed). For suites on the paper's grid the x axis is
the number of occlusions M; for other suites each scenario is one bar group.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - the backend must be chosen first

from .paper import PAPER_DISTANCE, PAPER_GENERALIZED  # noqa: E402
from .spec import TrialResult, TrialSpec  # noqa: E402
from .summary import distance_groups  # noqa: E402

__all__ = ["plot_distance"]

_COLOURS = {"baseline": "tab:blue", "rfgrasp": "tab:red"}


def plot_distance(specs: list[TrialSpec], results: dict[str, TrialResult], path: str | Path, title: str) -> Path:
    """Write the figure to ``path`` atomically and return the path."""
    path = Path(path)
    groups = distance_groups(specs, results)
    systems = list(dict.fromkeys(g.system for g in groups))
    fig, ax = plt.subplots(figsize=(6.0, 3.6), dpi=120)
    on_grid = all(s.occlusions_distractors is not None for s in specs)
    fallback = iter(plt.rcParams["axes.prop_cycle"].by_key()["color"][2:])
    for i, system in enumerate(systems):
        mine = [g for g in groups if g.system == system]
        colour = _COLOURS.get(system) or next(fallback)
        label = mine[0].label
        if on_grid:
            pts = [(int(g.key.removeprefix("M=")), g.distance_stats()) for g in mine]
            pts = [(m, st) for m, st in pts if st is not None]
            if pts:
                ax.errorbar(
                    [m for m, _ in pts],
                    [st[0] for _, st in pts],
                    yerr=[st[1] for _, st in pts],
                    color=colour,
                    marker="o",
                    capsize=3,
                    label=f"{label} (ours)",
                )
            paper = PAPER_DISTANCE.get(system)
            if paper:
                ms = sorted(paper)
                ax.errorbar(
                    [m + 0.08 for m in ms],
                    [paper[m][0] for m in ms],
                    yerr=[paper[m][1] for m in ms],
                    color=colour,
                    marker="s",
                    linestyle="--",
                    alpha=0.45,
                    capsize=3,
                    label=f"{label} (paper)",
                )
        else:
            width = 0.8 / max(1, len(systems))
            xs, means, stds = [], [], []
            for j, g in enumerate(mine):
                st = g.distance_stats()
                if st is not None:
                    xs.append(j + i * width)
                    means.append(st[0])
                    stds.append(st[1])
            ax.bar(xs, means, width=width, yerr=stds, color=colour, capsize=3, label=f"{label} (ours)")
            if system == "rfgrasp":
                refs = [(j, PAPER_GENERALIZED[g.key]) for j, g in enumerate(mine) if g.key in PAPER_GENERALIZED]
                if refs:
                    ax.plot(
                        [j + i * width for j, _ in refs],
                        [ref.distance_mean for _, ref in refs],
                        "k_",
                        markersize=18,
                        linestyle="none",
                        label=f"{label} (paper mean)",
                    )
            ax.set_xticks([j + 0.4 - width / 2 for j in range(len(mine))], [g.key for g in mine])
    if on_grid:
        ax.set_xlabel("# occlusions (M)")
        ax.set_xticks(range(0, 6))
    ax.set_ylabel("Travelled distance [m]")
    ax.set_ylim(bottom=0)
    ax.set_title(title, fontsize=10)
    ax.legend(frameon=False, fontsize=8, loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    fig.savefig(tmp, format="png")
    plt.close(fig)
    os.replace(tmp, path)
    return path

"""The paper's reported figures, in one place, so every table and plot quotes the same numbers.

Boroushaki et al., "Robotic Grasping of Fully-Occluded Objects using RF Perception" (ICRA 2021):
Table I (completion per scenario), Fig. "Traveled Distance" (mean and standard deviation per number
of occlusions M, read from the figure's data table), grasp efficiency (Sec. VII-c) and the generalized
tasks (Sec. VII-B). System keys are the ones the built-in suites use: ``rfgrasp`` and ``baseline``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "PAPER_SCENARIOS",
    "PAPER_COMPLETION",
    "PAPER_DISTANCE",
    "PAPER_GRASP_EFFICIENCY",
    "PAPER_GENERALIZED",
    "TaskReference",
    "SYSTEM_LABELS",
]

#: Table I's scenario grid: (M occlusions, N distractor objects).
PAPER_SCENARIOS: tuple[tuple[int, int], ...] = ((0, 5), (1, 1), (2, 5), (3, 10), (4, 13), (5, 15))

SYSTEM_LABELS: dict[str, str] = {"rfgrasp": "RF-Grasp", "baseline": "Baseline"}

#: Table I: completed trials out of 10, per system and (M, N).
PAPER_COMPLETION: dict[str, dict[tuple[int, int], tuple[int, int]]] = {
    "baseline": {
        (0, 5): (10, 10),
        (1, 1): (10, 10),
        (2, 5): (10, 10),
        (3, 10): (8, 10),
        (4, 13): (7, 10),
        (5, 15): (8, 10),
    },
    "rfgrasp": {mn: (10, 10) for mn in PAPER_SCENARIOS},
}

#: Fig. "Traveled Distance": (mean, standard deviation) in metres per M, over successful trials.
PAPER_DISTANCE: dict[str, dict[int, tuple[float, float]]] = {
    "baseline": {0: (0.95, 0.38), 1: (1.80, 0.68), 2: (2.43, 0.77), 3: (3.2, 1.57), 4: (3.42, 1.1), 5: (2.9, 1.05)},
    "rfgrasp": {0: (0.96, 0.44), 1: (1.42, 0.22), 2: (1.40, 0.26), 3: (1.8, 0.37), 4: (1.82, 0.54), 5: (1.57, 0.45)},
}

#: Sec. VII-c: successful grasps / all grasps over trials whose exploration succeeded.
PAPER_GRASP_EFFICIENCY: dict[str, float] = {"rfgrasp": 0.78, "baseline": 0.68}


@dataclass(frozen=True)
class TaskReference:
    """One generalized task as the paper reports it (RF-Grasp only; the baseline cannot do these)."""

    completed: int
    trials: int
    distance_mean: float
    distance_std: float | None


#: Sec. VII-B, keyed by the built-in ``generalized`` suite's scenario names.
PAPER_GENERALIZED: dict[str, TaskReference] = {
    "soft_cover": TaskReference(5, 5, 2.68, 0.98),
    "multi_pile": TaskReference(3, 3, 4.13, 1.91),
    # One trial, three objects sorted: the total distance.
    "prioritized_sorting": TaskReference(1, 1, 16.18, None),
}

"""Everything the runtime logs once per tick besides what skills and the world log themselves.

The tree (:class:`TreeView`), the fused map of the shared ``workspace_map`` whenever a frame was
fused into it (surface voxels, occluded voxels, occluded-region Gaussians with their traces,
frontiers, the vicinity of the last RF estimate on the blackboard), and the counters a person
follows over time under ``metrics/``: tool and exploration travel, grasp attempts and successes.
Skills stay free of view code: the view reads the run's shared state after each tick.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import py_trees
import rerun as rr

from ..interfaces import TagEstimate
from ..skill import SkillContext
from .logger import RerunLogger
from .tree_view import TreeView

__all__ = ["RunView", "METRIC_SERIES"]

#: run metric -> entity of its time series (the blueprint plots ``metrics/travel/**``, ``metrics/grasp/**``)
METRIC_SERIES = {
    "travelled_distance": "metrics/travel/tool",
    "exploration_distance": "metrics/travel/exploration",
    "grasp_attempts": "metrics/grasp/attempts",
    "grasp_successes": "metrics/grasp/successes",
}
_HOLD_TICKS = 10
_MAP_POINTS = 4000  # occluded voxels drawn per map update, subsampled


class RunView:
    """The run's rerun view; :meth:`log_tick` after each tick, :meth:`log_final` once at the end."""

    def __init__(
        self,
        root: py_trees.behaviour.Behaviour,
        logger: RerunLogger,
        context: SkillContext,
        blackboard: dict[str, Any] | None = None,
    ) -> None:
        self.logger = logger
        self.context = context
        self.tree = TreeView(root, logger, blackboard)
        self.tag_position: np.ndarray | None = None
        self._map_frames = 0
        self._metrics: dict[str, float] = {}
        self._logged_at: dict[str, int] = {}
        self._log_metrics()

    def log_tick(self) -> None:
        self.tree.log_tick()
        self._after_tick()

    def log_final(self) -> None:
        """Every node's status at the final time, so the last statuses show in the status timeline."""
        self.tree.log_tick(every_status=True)
        self._after_tick()

    def close(self) -> None:
        self.tree.close()

    def _after_tick(self) -> None:
        for _key, value in self.tree.written:
            if isinstance(value, TagEstimate):
                self.tag_position = np.asarray(value.position, dtype=float)
        world_map = self.context.resources.get("workspace_map")
        if world_map is not None and world_map.frames != self._map_frames:
            self._map_frames = world_map.frames
            world_map.log(
                self.logger, self.tag_position, max_unknown_points=_MAP_POINTS, unknown=False, heightmaps=False
            )
        self._log_metrics()

    def _log_metrics(self) -> None:
        metrics_of_world = getattr(self.context.world, "metrics", None)
        values = {**(metrics_of_world() if callable(metrics_of_world) else {}), **self.context.metrics.as_dict()}
        for name, entity in METRIC_SERIES.items():
            value = float(values.get(name, 0.0))
            last = self._metrics.get(name)
            held = self.logger.tick - self._logged_at.get(name, -_HOLD_TICKS) >= _HOLD_TICKS
            # A held value is re-logged now and then, so that a plot steps instead of ramping to the next change.
            if last is None or abs(value - last) > 1e-3 or held:
                self._metrics[name] = value
                self._logged_at[name] = self.logger.tick
                self.logger.log(entity, rr.Scalars(value))

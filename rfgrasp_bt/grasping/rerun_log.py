"""rerun views of a grasp decision under ``grasp/...``: maps, crop, attention kernel, Q map, chosen grasp."""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from ..perception.heightmap import HeightMaps
from ..viz.logger import RerunLogger
from .observation import AttentionCrop
from .policy import GraspDecision

__all__ = ["log_decision"]


def log_decision(
    logger: RerunLogger,
    heightmaps: HeightMaps,
    attention: AttentionCrop,
    decision: GraspDecision,
    jaw_length: float = 0.085,
) -> None:
    """Log one decision (no-op when the logger is disabled)."""
    if not logger.enabled:
        return
    logger.log("grasp/heightmap/color", rr.Image(heightmaps.color))
    logger.log("grasp/heightmap/height", rr.DepthImage(heightmaps.height, meter=1.0))
    logger.log("grasp/crop/color", rr.Image(attention.observation.color))
    logger.log("grasp/crop/height", rr.DepthImage(attention.observation.height, meter=1.0))
    logger.log("grasp/crop/kernel", rr.Tensor(attention.observation.kernel, dim_names=("row", "col")))
    logger.log("grasp/crop/q_map", rr.Tensor(decision.q_map, dim_names=("row", "col")))
    logger.log("grasp/crop/choice", rr.Points2D([[decision.col, decision.row]], radii=1.5, colors=[(255, 255, 255)]))
    half = 0.5 * jaw_length * np.array([math.cos(decision.yaw), math.sin(decision.yaw), 0.0])
    logger.log(
        "grasp/chosen",
        rr.LineStrips3D([[decision.position - half, decision.position + half]], colors=[(255, 200, 0)], radii=0.003),
        rr.Points3D([decision.position], radii=0.006, colors=[(255, 200, 0)]),
    )
    logger.log("grasp/q_value", rr.Scalars(decision.q_value))

"""rerun views of a grasp decision: the height map with the crop, the crop with the RF kernel and
Q map over it, the chosen pixel, and the chosen grasp in 3D.

2D (``grasp/heightmap/...`` and ``grasp/crop/...``, one image space each, so nothing lands on
another image's corner): the fused colour height map with the crop's outline and the choice; the
crop's colour image under the RF kernel and the Q map (colour-mapped RGBA layers), and the choice
(a pixel spans [i, i + 1] in rerun's image space).
3D: the jaw line and grasp point under ``world/grasp/chosen``. Counters ``grasp/q_value``.
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from ..perception.heightmap import HeightMaps
from ..viz.images import overlay
from ..viz.logger import RerunLogger
from .observation import AttentionCrop
from .policy import GraspDecision

__all__ = ["log_decision"]

_CHOICE = (255, 255, 255)
_GRASP = (255, 200, 0)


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
    crop = attention.crop
    corner = np.array(heightmaps.world_to_pixel(crop.pixel_to_world((0, 0))), dtype=float)
    rows, cols = crop.shape
    chosen_rc = corner + (decision.row, decision.col)
    logger.log("grasp/heightmap/color", rr.Image(heightmaps.color, draw_order=0.0))
    logger.log("grasp/heightmap/height", rr.DepthImage(heightmaps.height, meter=1.0, draw_order=-1.0))
    logger.log(
        "grasp/heightmap/crop",
        rr.Boxes2D(mins=[(corner[1], corner[0])], sizes=[(cols, rows)], colors=[(230, 60, 200)], labels=["RF crop"]),
    )
    logger.log("grasp/heightmap/choice", rr.Points2D([chosen_rc[::-1] + 0.5], radii=2.0, colors=[_CHOICE]))
    logger.log("grasp/crop/color", rr.Image(attention.observation.color, draw_order=0.0))
    logger.log("grasp/crop/height", rr.DepthImage(attention.observation.height, meter=1.0, draw_order=-1.0))
    logger.log("grasp/crop/kernel", rr.Image(overlay(attention.observation.kernel, "magma", 0.35), draw_order=1.0))
    logger.log("grasp/crop/q_map", rr.Image(overlay(decision.q_map, "turbo", 0.45), draw_order=2.0))
    logger.log(
        "grasp/crop/choice",
        rr.Points2D(
            [[decision.col + 0.5, decision.row + 0.5]],
            radii=1.5,
            colors=[_CHOICE],
            labels=[f"Q {decision.q_value:.2f}"],
            draw_order=3.0,
        ),
    )
    half = 0.5 * jaw_length * np.array([math.cos(decision.yaw), math.sin(decision.yaw), 0.0])
    logger.log(
        "world/grasp/chosen",
        rr.LineStrips3D([[decision.position - half, decision.position + half]], colors=[_GRASP], radii=0.004),
        rr.Points3D([decision.position], radii=0.008, colors=[_GRASP], labels=["grasp"]),
    )
    logger.log("grasp/q_value", rr.Scalars(decision.q_value))

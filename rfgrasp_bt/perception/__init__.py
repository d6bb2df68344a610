"""Perception: RGB-D frames -> TSDF -> occluded-region Gaussians, frontiers, visibility; heightmaps.

Entry point: :class:`WorkspaceMap`. Heightmap helpers for grasping: :func:`rf_crop`, :func:`rf_kernel`;
the baseline's colour attention: :func:`green_mask`, :func:`sees_green_target`.
"""

from rfgrasp_bt.lazy import lazy_exports

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "color": ["count_green_pixels", "green_mask", "sees_green_target"],
        "heightmap": ["HeightMaps", "rf_crop", "rf_kernel"],
        "regions": ["OccludedRegion"],
        "workspace_map": [
            "CRITERION_BOTH",
            "CRITERION_TRACE",
            "CRITERION_VISIBILITY",
            "TerminationResult",
            "WorkspaceMap",
        ],
    },
)

__all__ = [
    "WorkspaceMap",
    "TerminationResult",
    "OccludedRegion",
    "HeightMaps",
    "rf_crop",
    "rf_kernel",
    "green_mask",
    "count_green_pixels",
    "sees_green_target",
    "CRITERION_TRACE",
    "CRITERION_VISIBILITY",
    "CRITERION_BOTH",
]

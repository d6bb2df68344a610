"""The default rerun layout of a run, arranged for a 1600 x 1000 window, every view named.

Left: the 3D workspace over the wrist camera and the grasp maps. Middle: the behaviour tree over its
node status timeline. Right: one time series per kind of quantity over the text logs. Entity roots:
``world/`` (scene, arm, camera, RF), ``perception/`` (fused map, regions, frontiers), ``plan/`` (paths,
solver figures), ``rfid/`` (3D); ``grasp/`` (2D maps); ``metrics/`` (counters); ``tree/`` (tree view).
"""

from __future__ import annotations

import rerun.blueprint as rrb

from .tree_view import panel_bounds

__all__ = ["default_blueprint", "TIME_SERIES"]

#: (view name, entities): one plot per kind of quantity, so no axis mixes metres with seconds
TIME_SERIES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("travel (m)", ("metrics/travel/**",)),
    ("target uncertainty trace (m²)", ("perception/target_trace", "plan/trace/target", "plan/predicted_trace/target")),
    ("visible fraction near the tag", ("perception/visible_fraction",)),
    ("planning time (s)", ("plan/solver/time",)),
    ("grasp attempts", ("metrics/grasp/**",)),
)


def _log_view(origin: str, name: str) -> rrb.TextLogView:
    columns = rrb.TextLogColumns(
        timeline_columns=[
            rrb.encodings.TimelineColumn("tick", visible=False),  # too narrow a column: '#...'
            rrb.encodings.TimelineColumn("sim_time"),
            rrb.encodings.TimelineColumn("log_time", visible=False),
        ],
        text_log_columns=["loglevel", "body"],
    )
    return rrb.TextLogView(origin=origin, name=name, columns=columns)


def default_blueprint() -> rrb.Blueprint:
    """The layout ``rfgrasp run --rerun`` sends with the recording."""
    workspace = rrb.Spatial3DView(
        origin="/",
        contents=[
            "+ world/**",
            "- world/camera/depth",  # the clipped cloud perception/cloud stands for it in 3D
            "+ perception/**",
            "- perception/heightmap/**",
            "- perception/unknown",  # every unobserved voxel (when logged): a haze over the whole table
            "+ plan/**",
            "- plan/frustum",  # a view pyramid per planned step: a thicket; one click shows it
            "+ rfid/**",
        ],
        name="workspace (3D)",
        eye_controls=rrb.EyeControls3D(position=(0.95, -1.05, 0.85), look_target=(0.0, 0.0, 0.08), eye_up=(0, 0, 1)),
    )
    camera = rrb.Tabs(
        rrb.Spatial2DView(origin="world/camera", contents="$origin/rgb", name="wrist camera"),
        rrb.Spatial2DView(origin="world/camera", contents="$origin/depth", name="wrist depth"),
    )
    grasp = rrb.Tabs(
        rrb.Spatial2DView(origin="grasp/crop", name="grasp: RF crop, kernel, Q map"),
        rrb.Spatial2DView(origin="grasp/heightmap", name="grasp: height map and crop"),
    )
    plots = [
        rrb.TimeSeriesView(
            origin="/",
            contents=[f"+ {path}" for path in paths],
            name=name,
            axis_x=rrb.TimeAxis(link="LinkToGlobal"),  # one time range for every plot
        )
        for name, paths in TIME_SERIES
    ]
    bounds = panel_bounds()
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(workspace, rrb.Horizontal(camera, grasp), row_shares=[3, 2]),
            rrb.Vertical(
                rrb.GraphView(
                    origin="tree/graph",
                    name="behaviour tree",
                    visual_bounds=rrb.VisualBounds2D(x_range=bounds[0], y_range=bounds[1]),
                ),
                rrb.StateTimelineView(
                    origin="tree/status",
                    name="node status",
                    # up to the cursor and a little past it, so the statuses at the cursor have width
                    time_view=rrb.TimeAxis(
                        view_range=rrb.TimeRange(
                            start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative(seq=15)
                        )
                    ),
                ),
                row_shares=[5, 3],
            ),
            rrb.Vertical(
                *plots,
                rrb.Tabs(
                    _log_view("tree/feedback", "feedback"),
                    _log_view("tree/blackboard", "blackboard"),
                    rrb.TextDocumentView(origin="tree/text", name="tree as text"),
                    _log_view("plan/solver/status", "solver"),
                ),
                row_shares=[1] * len(plots) + [3],
            ),
            column_shares=[5, 3.5, 3],
        ),
        collapse_panels=True,
    )

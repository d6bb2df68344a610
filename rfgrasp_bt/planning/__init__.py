"""RF-visual servoing planner: Gaussian belief-space trajectory optimisation (paper Sec. IV)."""

from rfgrasp_bt.lazy import lazy_exports

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "belief": ["CameraModel"],
        "gbsp": ["GBSPPlanner", "PlannerConfig", "PlanResult"],
        "obstacles": ["ObstacleBox", "fit_boxes", "pedestal_box"],
        "seed": ["clear_viewpoint", "look_at_viewpoint", "over_the_top", "ranked_viewpoints", "straight_line_seed"],
        "symbolic_kinematics": ["SymbolicArm"],
    },
)

__all__ = [
    "CameraModel",
    "GBSPPlanner",
    "PlannerConfig",
    "PlanResult",
    "ObstacleBox",
    "fit_boxes",
    "pedestal_box",
    "clear_viewpoint",
    "look_at_viewpoint",
    "ranked_viewpoints",
    "over_the_top",
    "straight_line_seed",
    "SymbolicArm",
]

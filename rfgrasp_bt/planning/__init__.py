"""RF-visual servoing planner: Gaussian belief-space trajectory optimisation (paper Sec. IV)."""

from .belief import CameraModel
from .gbsp import GBSPPlanner, PlannerConfig, PlanResult
from .ik import solve_pose_ik
from .obstacles import ObstacleBox, fit_boxes, pedestal_box
from .seed import clear_viewpoint, look_at_viewpoint, over_the_top, ranked_viewpoints, straight_line_seed
from .symbolic_kinematics import SymbolicArm

__all__ = [
    "CameraModel",
    "GBSPPlanner",
    "PlannerConfig",
    "PlanResult",
    "ObstacleBox",
    "fit_boxes",
    "pedestal_box",
    "solve_pose_ik",
    "clear_viewpoint",
    "look_at_viewpoint",
    "ranked_viewpoints",
    "over_the_top",
    "straight_line_seed",
    "SymbolicArm",
]

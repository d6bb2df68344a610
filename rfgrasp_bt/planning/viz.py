"""rerun views of a plan under ``plan/...``: trajectories, frustums along the plan, traces, solver figures."""

from __future__ import annotations

import numpy as np
import rerun as rr

from ..config import WORKSPACE
from ..kinematics import UR5E, ArmModel, camera_pose, tool_pose
from ..viz.logger import RerunLogger
from .belief import CameraModel
from .gbsp import PlanResult

__all__ = ["log_plan", "log_executed", "frustum_lines"]

_PLAN = (40, 200, 255)
_SEED = (160, 160, 160)
_TOOL = (255, 170, 40)
_EXECUTED = (60, 220, 90)


def frustum_lines(pose: np.ndarray, camera: CameraModel, depth: float = 0.25) -> list[np.ndarray]:
    """Eight segments drawing the view pyramid of a camera pose, cut at ``depth`` m."""
    x, y = np.tan(camera.half_fov_x) * depth, np.tan(camera.half_fov_y) * depth
    corners_cam = np.array([[x, y, depth], [-x, y, depth], [-x, -y, depth], [x, -y, depth]])
    corners = corners_cam @ pose[:3, :3].T + pose[:3, 3]
    apex = pose[:3, 3]
    lines = [np.array([apex, c]) for c in corners]
    lines += [np.array([corners[i], corners[(i + 1) % 4]]) for i in range(4)]
    return lines


def log_plan(
    logger: RerunLogger,
    result: PlanResult,
    camera: CameraModel,
    base: np.ndarray | None = None,
    arm: ArmModel = UR5E,
) -> None:
    """The planned and seed camera paths, the tool path, frustums along the plan, and solver figures."""
    if not logger.enabled:
        return
    base = WORKSPACE.base_pose() if base is None else base
    poses = [camera_pose(q, base, arm) for q in result.joint_trajectory]
    tools = np.array([tool_pose(q, base, arm)[:3, 3] for q in result.joint_trajectory])
    seed = np.array([camera_pose(q, base, arm)[:3, 3] for q in result.seed_trajectory])
    logger.log("plan/trajectory/camera", rr.LineStrips3D([result.camera_path], colors=[_PLAN], radii=0.004))
    logger.log("plan/trajectory/tool", rr.LineStrips3D([tools], colors=[_TOOL], radii=0.003))
    logger.log("plan/trajectory/seed", rr.LineStrips3D([seed], colors=[_SEED], radii=0.002))
    frustums = [line for pose in poses[1:] for line in frustum_lines(pose, camera)]
    logger.log("plan/frustum", rr.LineStrips3D(frustums, colors=[_PLAN], radii=0.001))
    for i, trace in enumerate(result.predicted_traces[0]):
        name = "target" if i == result.target_index else f"region_{i}"
        logger.log(f"plan/trace/{name}", rr.Scalars([float(trace)]))
        logger.log(f"plan/predicted_trace/{name}", rr.Scalars([float(result.predicted_traces[-1, i])]))
    logger.log("plan/cost/total", rr.Scalars([result.cost]))
    logger.log("plan/cost/seed", rr.Scalars([result.seed_cost]))
    for term, value in result.cost_terms.items():
        logger.log(f"plan/cost/{term}", rr.Scalars([value]))
    logger.log("plan/solver/time", rr.Scalars([result.solve_time]))
    logger.log("plan/solver/iterations", rr.Scalars([float(result.iterations)]))
    logger.log("plan/solver/fallback", rr.Scalars([float(result.used_fallback)]))
    logger.log("plan/solver/status", rr.TextLog(result.message, level="WARN" if result.used_fallback else "INFO"))


def log_executed(logger: RerunLogger, camera_path: list[np.ndarray]) -> None:
    """The camera path actually travelled so far."""
    if logger.enabled and len(camera_path) > 1:
        logger.log("plan/executed/camera", rr.LineStrips3D([np.array(camera_path)], colors=[_EXECUTED], radii=0.004))

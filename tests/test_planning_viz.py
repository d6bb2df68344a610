"""rerun output of a plan: frustum geometry and that a plan logs under plan/... without a viewer."""

from __future__ import annotations

import numpy as np
from planning_scenes import planner_scene

from rfgrasp_bt.planning import CameraModel, GBSPPlanner
from rfgrasp_bt.planning.viz import frustum_lines, log_executed, log_plan
from rfgrasp_bt.viz.logger import NULL_LOGGER, RerunLogger


def test_frustum_lines_start_at_the_camera_and_span_the_field_of_view() -> None:
    camera = CameraModel()
    pose = np.eye(4)
    pose[:3, 3] = (0.1, 0.2, 0.5)
    lines = frustum_lines(pose, camera, depth=0.3)
    assert len(lines) == 8
    for line in lines[:4]:
        np.testing.assert_allclose(line[0], pose[:3, 3])
        ray = line[1] - pose[:3, 3]
        assert abs(ray[2] - 0.3) < 1e-12
        assert abs(abs(ray[0]) - 0.3 * np.tan(camera.half_fov_x)) < 1e-12


def test_plan_logs_to_a_recording() -> None:
    scene = planner_scene(0, regions=2)
    result = GBSPPlanner().plan(scene.q0, scene.regions, scene.tag, scene.boxes)
    logger, sink = RerunLogger.in_memory()
    log_plan(logger, result, CameraModel())
    log_executed(logger, list(result.camera_path))
    assert len(sink.drain_as_bytes()) > 1000
    log_plan(NULL_LOGGER, result, CameraModel())  # disabled: a no-op

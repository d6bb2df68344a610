"""What a person watching a run in rerun sees: each task tree's recording, read back entity by entity.

The tree panel (status circles, labels, legend, edges; folding for big trees), the status timeline
in the same palette with the last tick's statuses logged, the arm drawn link by link, the depth
cloud clipped to the workspace, the fused map, occluded-region Gaussians, frontiers, RF estimates,
plans, the chosen grasp in 3D, the growing tool path, camera frames and grasp maps as images.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import py_trees
import pytest
import torch
from py_trees.common import Status
from recordings import Entity, read_recording
from task_outcomes import LIMITS, ROOT, TASKS, recorded_task

from rfgrasp_bt.config import WORKSPACE
from rfgrasp_bt.kinematics import GRIPPER, UR5E, forward_kinematics, link_cylinders, link_frames
from rfgrasp_bt.registry import default_registry
from rfgrasp_bt.runtime import run_tree
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.tree import build_tree, load_tree
from rfgrasp_bt.viz.logger import RerunLogger
from rfgrasp_bt.viz.scene3d import ArmView
from rfgrasp_bt.viz.tree_view import MAX_ROWS, STATUS_COLORS, collapsed_subtrees, outline_layout

SEED = 0
#: with pytest-xdist, on the worker that also runs tests/test_tasks_e2e.py (they share the recorded runs)
pytestmark = pytest.mark.xdist_group("task_runs")


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


#: every shipped tree, on its scenario (the baseline on the single-target scene)
TREES = {
    **{task: (spec.tree, spec.scenario) for task, spec in TASKS.items()},
    "baseline_single_target": (ROOT / "trees/baseline_single_target.yaml", TASKS["single_target"].scenario),
}


def _recorded(name: str, tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], dict[str, Entity], Any]:
    tree, scenario = TREES[name]
    py_trees.blackboard.Blackboard.clear()
    if name in TASKS:  # the same recorded run the end-to-end test judges
        outcome, path = recorded_task(name, tmp_path_factory.getbasetemp())
        return outcome, read_recording(path), build_tree(load_tree(tree, default_registry())).root
    path = tmp_path_factory.mktemp(name) / f"{name}.rrd"
    logger = RerunLogger.to_file(path)
    world = load_world(scenario, seed=SEED, logger=logger)
    try:
        result = run_tree(tree, world, limits=LIMITS, logger=logger)
    finally:
        world.close()
        logger.close()
    outcome = {"status": result.status, "sim_time": result.sim_time, **result.metrics}
    return outcome, read_recording(path), build_tree(load_tree(tree, default_registry())).root


@pytest.fixture(scope="module", params=list(TREES))
def recorded(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Any:
    return (request.param, *_recorded(request.param, tmp_path_factory))


def _count(entity: Entity, component: str) -> int:
    return len(entity.last(component))


def _most(entity: Entity, component: str) -> int:
    """The most instances the entity showed at any time."""
    return max(len(value) for value in entity.values(component))


def _with(entities: dict[str, Entity], prefix: str, component: str) -> dict[str, Entity]:
    return {path: e for path, e in entities.items() if path.startswith(prefix) and component in e.components}


@pytest.mark.slow
def test_the_tree_panel_and_timeline_show_every_node_and_the_final_statuses(recorded: Any) -> None:
    task, outcome, entities, root = recorded
    nodes = _preorder(root)
    # A tree of more than MAX_ROWS nodes ends with its finished subtrees folded (each a "[+k]" row).
    folded = collapsed_subtrees(root, MAX_ROWS)
    shown = [n for n in nodes if not any(a.id in folded for a in _ancestors(n))]
    assert len(nodes) <= MAX_ROWS or folded, "a tree too tall for the panel folds"
    graph = entities["tree/graph/nodes"]
    assert _count(graph, "GraphNodes:node_ids") == len(shown) + len(STATUS_COLORS)  # every shown node + the legend
    assert _count(graph, "GraphEdges:edges") == len(shown) - 1
    labels = entities["tree/graph/labels"].last("GraphNodes:labels")
    names = [node.name + (f" [+{len(_preorder(node)) - 1}]" if node.id in folded else "") for node in shown]
    assert names == labels[: len(shown)]
    assert labels[len(shown) :] == [status.value for status in STATUS_COLORS]
    statuses = _with(entities, "tree/status/", "StateChange:state")
    assert len(statuses) == len(nodes)
    final_tick = max(max(e.ticks("StateChange:state")) for e in statuses.values())
    root_path = min(statuses)  # 00_<root>
    assert statuses[root_path].last("StateChange:state") == [outcome["status"]]
    for path, entity in statuses.items():
        assert entity.ticks("StateChange:state")[-1] == final_tick, f"{path}: no status at the last tick"
        configuration = entity.static["StateConfiguration:values"]
        assert configuration == [status.value for status in STATUS_COLORS]
    invalid_grey = entities[root_path].static["StateConfiguration:colors"][0]
    r, g, b = (invalid_grey >> 24) & 255, (invalid_grey >> 16) & 255, (invalid_grey >> 8) & 255
    assert max(r, g, b) - min(r, g, b) < 16, "INVALID is a neutral grey"


@pytest.mark.slow
def test_the_arm_is_drawn_part_by_part_and_moves(recorded: Any) -> None:
    _task, _outcome, entities, _root = recorded
    links, gripper = entities["world/arm/links"], entities["world/arm/gripper"]
    assert len(links.static["Cylinders3D:radii"]) == 1 + sum(len(c) for c in link_cylinders(UR5E))
    assert len(gripper.static["Boxes3D:half_sizes"]) == 4  # palm, two fingers, camera body
    assert len(links.ticks("Cylinders3D:centers")) > 10, "the arm moves during the run"
    assert len(gripper.ticks("Boxes3D:centers")) > 10


def test_the_arm_view_puts_each_part_where_the_kinematics_put_it(tmp_path: Path) -> None:
    path = tmp_path / "arm.rrd"
    logger = RerunLogger.to_file(path)
    base = WORKSPACE.base_pose()
    view = ArmView(logger, base)
    view.log_static()
    q = np.array([0.3, -1.2, 1.4, -1.8, -1.57, 0.2])
    view.log(q, opening=0.04)
    logger.close()
    entities = read_recording(path)
    flange = forward_kinematics(q, base)
    palm = np.array(entities["world/arm/gripper"].last("Boxes3D:centers")[0])
    assert palm == pytest.approx(flange[:3, :3] @ [0, 0, GRIPPER.palm_size[2] / 2] + flange[:3, 3], abs=1e-5)
    fingers = np.array(entities["world/arm/gripper"].last("Boxes3D:centers")[1:3])
    assert np.linalg.norm(fingers[0] - fingers[1]) == pytest.approx(0.04 + GRIPPER.finger_size[0], abs=1e-5)
    centers = np.array(entities["world/arm/links"].last("Cylinders3D:centers"))
    frames = link_frames(q, base)
    wrist_3 = link_cylinders(UR5E)[5][-1]  # the last link's tube along its d offset, on DH frame 5's z axis
    expected = frames[5] @ np.array([0, 0, (wrist_3.start[2] + wrist_3.end[2]) / 2, 1.0])
    assert centers[-1] == pytest.approx(expected[:3], abs=1e-5)


@pytest.mark.slow
def test_the_workspace_shows_the_map_regions_frontiers_rf_estimate_and_paths(recorded: Any) -> None:
    task, outcome, entities, root = recorded
    frames = len(entities["world/camera/rgb"].values("Image:buffer"))
    assert frames >= 2
    clouds = entities["perception/cloud"].rows["Points3D:positions"]
    assert len(clouds) == frames, "every frame perception used is shown"
    points = np.array([p for _, cloud in clouds for p in cloud])
    (x0, x1), (y0, y1) = WORKSPACE.x_range, WORKSPACE.y_range
    assert len(points) > 1000
    assert points[:, 0].min() >= x0 and points[:, 0].max() <= x1 and points[:, 1].min() >= y0
    assert points[:, 1].max() <= y1 and points[:, 2].max() <= 0.5
    assert _most(entities["perception/surface"], "Points3D:positions") > 100
    assert _most(entities["perception/frontiers"], "Points3D:positions") > 0
    regions = [_most(entities[p], "Ellipsoids3D:centers") for p in ("perception/regions", "perception/target_region")]
    assert sum(regions) >= 1
    if any(node.name == "locate_rfid" for node in root.iterate()):  # not the colour baseline
        assert _with(entities, "world/rf/tags/", "Ellipsoids3D:half_sizes"), "an RF estimate with its covariance"
    tcp = _with(entities, "world/tcp_path/", "LineStrips3D:strips")
    assert sum(len(e.last("LineStrips3D:strips")[0]) for e in tcp.values()) > 20, "a path, not a dot"
    decisions = entities["grasp/q_value"].values("Scalars:scalars")  # one per attempt_grasp decision
    assert len(entities["world/grasp/chosen"].values("LineStrips3D:strips")) == len(decisions) >= 1
    if outcome.get("exploration_distance", 0.0) > 0:
        for path in ("plan/trajectory/camera", "plan/trajectory/seed", "plan/executed/camera"):
            assert "LineStrips3D:strips" in entities[path].components, path


@pytest.mark.slow
def test_images_and_time_series_are_ones_a_view_draws(recorded: Any) -> None:
    task, outcome, entities, _root = recorded
    for path in ("grasp/crop/kernel", "grasp/crop/q_map", "grasp/crop/color", "grasp/heightmap/color"):
        assert "Image:buffer" in entities[path].components, path
        assert not any(c.startswith("Tensor") for c in entities[path].components)
    assert "Boxes2D:half_sizes" in entities["grasp/heightmap/crop"].components
    travel = entities["metrics/travel/tool"].values("Scalars:scalars")
    assert travel[-1][0] == pytest.approx(outcome["travelled_distance"], abs=0.01)
    assert entities["metrics/grasp/attempts"].last("Scalars:scalars") == [outcome.get("grasp_attempts", 0.0)]


def _chain(depth: int, fan: int) -> py_trees.behaviour.Behaviour:
    """A balanced tree of sequences with ``fan`` children per level, ``depth`` levels below the root."""
    if depth == 0:
        return py_trees.behaviours.Success(name="leaf")
    return py_trees.composites.Sequence(
        name=f"level {depth}", memory=True, children=[_chain(depth - 1, fan) for _ in range(fan)]
    )


def test_a_forty_node_tree_folds_finished_subtrees_and_keeps_the_running_branch_open() -> None:
    root = _chain(3, 3)  # 1 + 3 + 9 + 27 = 40 nodes
    assert len(list(root.iterate())) == 40
    assert collapsed_subtrees(root, MAX_ROWS) and len(list(root.iterate())) > MAX_ROWS
    running = root.children[1].children[2]
    for node in (root, root.children[1], running):
        node.status = Status.RUNNING
    collapsed = collapsed_subtrees(root, MAX_ROWS)
    assert running.id not in collapsed and root.children[1].id not in collapsed
    shown = [n for n in root.iterate() if not any(a.id in collapsed for a in _ancestors(n))]
    assert len(shown) <= MAX_ROWS
    assert all(leaf in shown for leaf in running.children), "the running branch stays open"


def test_the_outline_gives_each_node_its_own_row_indented_by_depth(data_dir: Path, registry: Any) -> None:
    root = build_tree(load_tree(data_dir / "examples" / "retrieve.yaml", registry)).root
    nodes = _preorder(root)
    positions = outline_layout(nodes)
    assert len({y for _, y in positions}) == len(nodes)
    for node, (x, _) in zip(nodes, positions, strict=True):
        assert x == pytest.approx(len(_ancestors(node)) * positions[1][0])


def _preorder(node: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    return [node] + [n for child in node.children for n in _preorder(child)]


def _ancestors(node: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    found = []
    while node.parent is not None:
        node = node.parent
        found.append(node)
    return found

"""End to end: each of the four task trees on its seeded scenario in the pybullet world.

Outcomes are asserted from the world's ground truth (target lifted, cover moved aside, every target
in the bin), never from the tree's status alone.
"""

from __future__ import annotations

import pytest
import torch
from task_outcomes import LIMITS, TASKS, recorded_task, run_task

from rfgrasp_bt.runtime import RunResult, run_tree

#: with pytest-xdist, on the worker that also runs tests/test_run_view.py (they share the recorded runs)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("task_runs")]


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.mark.parametrize("task", list(TASKS))
def test_task_completes_by_ground_truth(task: str, tmp_path_factory: pytest.TempPathFactory) -> None:
    outcome, _recording = recorded_task(task, tmp_path_factory.getbasetemp())
    assert outcome["completed"], f"{task}: {outcome['judged']}; tree {outcome['status']} {outcome['failure']}"
    assert outcome["status"] == "SUCCESS", outcome["failure"]
    assert outcome["grasp_attempts"] >= 1


@pytest.mark.parametrize("seed", [1, 3, 7])
def test_sorting_completes_where_carries_approaches_and_the_servo_used_to_fail(seed: int) -> None:
    """Seed 1: a carry over the robot's base flung an item; 7: a grasp approach swept through the box and
    pushed the last item out of reach; 3: the servo stalled in front of the box hiding the first item."""
    outcome = run_task("prioritized_sorting", seed=seed)
    assert outcome["completed"], f"{outcome['judged']}; tree {outcome['status']} {outcome['failure']}"
    assert outcome["grasp_attempts"] <= 30
    assert outcome["exploration_distance"] <= 15.0


def _stress_soft_cover(seed: int) -> tuple[RunResult, bool, str, float]:
    """The shipped soft-cover tree on the stress suite's soft_cover scene of ``seed``: the run, whether the ground
    truth calls it completed (and why), and the contacts the world counted."""
    from rfgrasp_bt.sim.scenarios import generate_stress
    from rfgrasp_bt.sim.world import load_world

    task = TASKS["soft_cover"]
    with load_world(generate_stress("soft_cover", seed=seed), seed=seed) as world:
        targets = list(world.spec.targets)
        start = {"tag_positions": world.ground_truth.tag_positions()}
        result = run_tree(task.tree, world, parameters={"target": targets[0]}, limits=LIMITS)
        completed, why = task.judge(world, targets, start)
        return result, completed, why, world.metrics()["collisions"]


def test_soft_cover_drags_a_cover_leaning_on_a_box_off_it_then_retrieves_the_target() -> None:
    """Stress soft_cover seed 568: the cover leans on a 23.5 cm box over the target and nothing on it can be pinched
    (the tree used to try three pinches and ten grasps, each refused, from the same pose). The shipped tree drags it
    off the box, pinches it where it fell, sets it aside and lifts the target, touching nothing but the cover."""
    result, completed, why, collisions = _stress_soft_cover(568)
    assert completed, f"{why}; tree {result.status}"
    assert result.metrics["covers_dragged"] == 1 and result.metrics["covers_removed"] == 1
    assert collisions == 0


def test_soft_cover_pinches_the_cover_where_the_wrist_clears_the_boxes_beside_it() -> None:
    """Stress soft_cover seed 610: the first pinch came down between two boxes and the wrist struck one (the pinch
    checked the upper arm and forearm only); with the wrist checked too the task completes without a contact."""
    result, completed, why, collisions = _stress_soft_cover(610)
    assert completed, f"{why}; tree {result.status}"
    assert collisions == 0

"""End to end: each of the four task trees on its seeded scenario in the pybullet world.

Outcomes are asserted from the world's ground truth (target lifted, cover moved aside, every target
in the bin), never from the tree's status alone.
"""

from __future__ import annotations

import pytest
import torch
from task_outcomes import TASKS, run_task

pytestmark = pytest.mark.slow


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.mark.parametrize("task", list(TASKS))
def test_task_completes_by_ground_truth(task: str) -> None:
    outcome = run_task(task, seed=0)
    assert outcome["completed"], f"{task}: {outcome['judged']}; tree {outcome['status']} {outcome['failure']}"
    assert outcome["status"] == "SUCCESS", outcome["failure"]
    assert outcome["grasp_attempts"] >= 1

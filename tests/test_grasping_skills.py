"""The grasp skills in the pybullet world: the primitive lifts, verify_rfid_moved tells target from neighbour."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import torch
from py_trees.blackboard import Blackboard
from py_trees.common import Status
from ticking import tick_until_done

from rfgrasp_bt.interfaces import TagEstimate
from rfgrasp_bt.skill import SkillContext
from rfgrasp_bt.skills.grasping import GRASP_REPORT, AttemptGrasp, VerifyRFIDMoved
from rfgrasp_bt.viz.logger import RerunLogger

torch.set_num_threads(1)

TARGET = "E200-TEST-TARGET"
SCENE = {
    "name": "grasp_skill_test",
    "targets": [TARGET],
    "objects": [
        {
            "name": "target",
            "shape": "box",
            "size": [0.05, 0.035, 0.04],
            "position": [0.2, 0.03],
            "color": "green",
            "tag": {"epc": TARGET},
        },
        {"name": "neighbour", "shape": "box", "size": [0.05, 0.035, 0.04], "position": [0.2, 0.16], "color": "red"},
    ],
}


@pytest.fixture()
def world() -> Iterator[object]:
    from rfgrasp_bt.sim.world import load_world

    w = load_world(SCENE, seed=7)
    yield w
    w.close()


def _estimate_at(world: object, position: np.ndarray) -> TagEstimate:
    """The target's RF estimate, moved to ``position``: an RF fix that points at the wrong item."""
    read = world.rfid.locate(TARGET)  # type: ignore[attr-defined]
    assert read is not None
    return TagEstimate(TARGET, np.asarray(position, float), read.covariance, read.time, read.antennas_used)


def _grasp(world: object, ctx: SkillContext, target: TagEstimate) -> Status:
    skill = AttemptGrasp("grasp", {"target": target, "policy": "heuristic"})
    skill.setup(context=ctx)
    return tick_until_done(skill, world)


def _verify(world: object, ctx: SkillContext) -> tuple[Status, str]:
    skill = VerifyRFIDMoved("verify", {"tag": TARGET})
    skill.setup(context=ctx)
    return tick_until_done(skill, world), skill.feedback_message


def test_lifting_the_target_is_verified_by_rf(world: object) -> None:
    logger, sink = RerunLogger.in_memory()
    ctx = SkillContext(world, logger=logger)  # type: ignore[arg-type]
    estimate = world.rfid.locate(TARGET)  # type: ignore[attr-defined]
    assert _grasp(world, ctx, estimate) == Status.SUCCESS
    assert world.ground_truth.is_lifted(TARGET)  # type: ignore[attr-defined]
    assert ctx.metrics.as_dict() == {"grasp_attempts": 1.0, "grasp_successes": 1.0}
    report = Blackboard.get(f"/{GRASP_REPORT}")
    assert report.holding and len(report.reads_before_lift) >= 1
    status, message = _verify(world, ctx)
    assert status == Status.SUCCESS, message
    assert "moved with the gripper" in message
    recorded = sink.drain_as_bytes()
    for path in (b"grasp/heightmap/height", b"grasp/crop/kernel", b"grasp/crop/q_map", b"grasp/chosen"):
        assert path in recorded


def test_lifting_a_neighbour_fails_verification(world: object) -> None:
    ctx = SkillContext(world)  # type: ignore[arg-type]
    neighbour = world.ground_truth.object_pose("neighbour")[:3, 3]  # type: ignore[attr-defined]
    assert _grasp(world, ctx, _estimate_at(world, neighbour)) == Status.SUCCESS
    assert "neighbour" in world.ground_truth.held_objects()  # type: ignore[attr-defined]
    assert not world.ground_truth.is_lifted(TARGET)  # type: ignore[attr-defined]
    status, message = _verify(world, ctx)
    assert status == Status.FAILURE
    assert "did not move with the gripper" in message


def test_a_grasp_at_empty_table_fails_and_is_counted(world: object) -> None:
    ctx = SkillContext(world)  # type: ignore[arg-type]
    assert _grasp(world, ctx, _estimate_at(world, np.array([0.05, -0.15, 0.02]))) == Status.FAILURE
    assert ctx.metrics.as_dict() == {"grasp_attempts": 1.0, "grasp_failures/nothing_held": 1.0}
    assert not Blackboard.get(f"/{GRASP_REPORT}").holding


def test_no_grasp_closes_on_the_top_of_a_tall_box_far_above_the_tag() -> None:
    """Stress single_target 399: the network's best grasp was the top of a 23 cm box beside the target, whose jaws
    slid down its faces (12 contacts) and held nothing. Here the estimate points at such a box: within ``max_rise``
    of the tag no grasp is left, and the skill refuses. With no limit it refuses too (it used to grasp the box's top
    and hold nothing): the fingers would come down through the box's top, a fixture's (``fingers_off_fixtures``)."""
    from rfgrasp_bt.sim.world import load_world

    box = {"kind": "box", "name": "box", "position": [0.2, 0.11], "size": [0.06, 0.15, 0.22], "yaw_deg": 90.0}
    outcomes = {}
    for rise in (0.15, 0.0):
        with load_world({**SCENE, "objects": SCENE["objects"][:1], "occluders": [box]}, seed=7) as world:
            ctx = SkillContext(world)  # type: ignore[arg-type]
            skill = AttemptGrasp(
                "grasp", {"target": _estimate_at(world, np.array([0.2, 0.11, 0.02])), "max_rise": rise}
            )
            skill.setup(context=ctx)
            status = tick_until_done(skill, world)
            outcomes[rise] = (status, skill.feedback_message, ctx.metrics.as_dict(), world.metrics()["collisions"])
    status, message, metrics, collisions = outcomes[0.15]
    assert status == Status.FAILURE and "it closes over 0.15 m above the target" in message
    assert "grasp_attempts" not in metrics and metrics["grasp_failures/refused"] == 1
    assert collisions == 0
    status, message, metrics, collisions = outcomes[0.0]
    assert status == Status.FAILURE and "it closes over" not in message
    assert "grasp_attempts" not in metrics and metrics["grasp_failures/refused"] == 1
    assert collisions == 0


def test_verify_without_a_grasp_says_so(world: object) -> None:
    status, message = _verify(world, SkillContext(world))  # type: ignore[arg-type]
    assert status == Status.FAILURE and message == "no grasp attempt to verify"


def _scripted_reads(world: object, monkeypatch: pytest.MonkeyPatch, offsets: list[tuple[float, float, float]]) -> None:
    """From now on the reader returns the target at its true position plus each offset in turn, cycling:
    multipath that biases most reads, each its own way, with a covariance as tight as an honest read's."""
    truth = world.ground_truth.tag_position(TARGET)  # type: ignore[attr-defined]
    reads = iter(offsets * 10)

    def locate(epc: str) -> TagEstimate:
        return TagEstimate(epc, truth + np.array(next(reads)), np.diag(np.square([0.007, 0.008, 0.009])))

    monkeypatch.setattr(world.rfid, "locate", locate)  # type: ignore[attr-defined]


BIASED = [(0.04, 0.07, 0.25), (0.09, 0.12, 0.37), (-0.08, -0.08, 0.31), (-0.19, 0.0, 0.23)]


def test_reads_on_while_the_reads_after_a_lift_disagree(world: object, monkeypatch: pytest.MonkeyPatch) -> None:
    ctx = SkillContext(world)  # type: ignore[arg-type]
    neighbour = world.ground_truth.object_pose("neighbour")[:3, 3]  # type: ignore[attr-defined]
    assert _grasp(world, ctx, _estimate_at(world, neighbour)) == Status.SUCCESS
    _scripted_reads(world, monkeypatch, [*BIASED, (0.003, -0.002, 0.01), (-0.004, 0.003, -0.008), (0.0, 0.004, 0.0)])
    status, message = _verify(world, ctx)
    assert status == Status.FAILURE
    assert "did not move with the gripper" in message and "(3 of 7 reads after the lift agree)" in message


def test_no_verdict_when_no_reads_after_the_lift_agree(world: object, monkeypatch: pytest.MonkeyPatch) -> None:
    ctx = SkillContext(world)  # type: ignore[arg-type]
    assert _grasp(world, ctx, world.rfid.locate(TARGET)) == Status.SUCCESS  # type: ignore[attr-defined]
    ring = [np.pi / 8 * k for k in range(16)]  # 12 cm and more apart: no two agree
    offsets = [(0.3 * np.cos(a), 0.3 * np.sin(a), 0.25 + 0.1 * (k % 2)) for k, a in enumerate(ring)]
    _scripted_reads(world, monkeypatch, offsets)
    status, message = _verify(world, ctx)
    assert status == Status.FAILURE
    assert message == (
        f"no verdict on {TARGET}: at most 1 of 16 RF reads after the lift agree with each other (need 3; multipath)"
    )


def test_reads_on_while_a_lift_and_rest_both_fit_the_reads(world: object, monkeypatch: pytest.MonkeyPatch) -> None:
    """Reads after the lift that each claim 10 cm of error: four cannot tell a 15 cm lift from rest, more can."""
    ctx = SkillContext(world)  # type: ignore[arg-type]
    assert _grasp(world, ctx, world.rfid.locate(TARGET)) == Status.SUCCESS  # type: ignore[attr-defined]
    truth = world.ground_truth.tag_position(TARGET)  # type: ignore[attr-defined]
    reads: list[TagEstimate] = []

    def locate(epc: str) -> TagEstimate:
        offset = 0.005 * np.array([(-1) ** len(reads), (-1) ** (len(reads) // 2), 0.0])
        reads.append(TagEstimate(epc, truth + offset, np.eye(3) * 0.1**2))
        return reads[-1]

    monkeypatch.setattr(world.rfid, "locate", locate)  # type: ignore[attr-defined]
    status, message = _verify(world, ctx)
    assert status == Status.SUCCESS and "moved with the gripper" in message, message
    assert 4 < len(reads) < 16, len(reads)

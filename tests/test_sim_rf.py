"""The RF reader: errors follow the configured model, through occluders too; tags ride on objects."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from rfgrasp_bt.interfaces import RFIDReader, TagEstimate
from rfgrasp_bt.motion import top_down_pose
from rfgrasp_bt.sim import load_world
from rfgrasp_bt.sim.scenarios import SCENARIO_DIR
from rfgrasp_bt.sim.scripted import scripted_pick
from rfgrasp_bt.yamlpos import load

EPC = "E200-0000-0001"
READS = 200


def _single_target(**rf: float) -> dict:
    doc = copy.deepcopy(load(SCENARIO_DIR / "single_target.yaml"))
    if rf:
        doc["rf"] = dict(rf)
    return doc


def _errors(scenario: dict, seed: int = 0) -> tuple[np.ndarray, np.ndarray, int]:
    """(errors (n, 3), covariances (n, 3, 3), missed reads) over READS reads of the target."""
    with load_world(scenario, seed=seed) as world:
        truth = world.ground_truth.tag_position(EPC)
        errors, covariances, missed = [], [], 0
        for _ in range(READS):
            estimate = world.rfid.locate(EPC)
            if estimate is None:
                missed += 1
                continue
            errors.append(estimate.position - truth)
            covariances.append(estimate.covariance)
    return np.array(errors), np.array(covariances), missed


def test_reader_protocol_and_inventory():
    with load_world("prioritized_sorting", seed=0) as world:
        assert isinstance(world.rfid, RFIDReader)
        inventory = world.rfid.inventory()
        epcs = {tag.epc for tag in inventory}
        assert len(epcs) == 6  # six tagged items, no untagged ones
        fragile = {tag.epc for tag in inventory if tag.attributes["category"] == "fragile"}
        assert fragile == set(world.spec.targets)
        estimate = world.rfid.locate("E200-0000-0101")
        assert isinstance(estimate, TagEstimate) and estimate.time == world.sim_time
        assert world.rfid.locate("NOT-A-TAG") is None


@pytest.mark.parametrize("range_noise", [0.01, 0.02])
def test_rf_error_over_200_reads_matches_the_configured_model(range_noise):
    errors, covariances, _ = _errors(_single_target(range_noise=range_noise))
    assert len(errors) >= 0.95 * READS
    predicted_std = np.sqrt(np.mean([np.diag(c) for c in covariances], axis=0))
    empirical_std = errors.std(axis=0)
    np.testing.assert_allclose(empirical_std, predicted_std, rtol=0.2)
    # Normalised estimation error squared: chi-square with 3 degrees of freedom, mean 3.
    nees = np.mean([e @ np.linalg.solve(c, e) for e, c in zip(errors, covariances, strict=True)])
    assert 2.4 < nees < 3.6
    assert np.all(np.abs(errors.mean(axis=0)) < 0.3 * empirical_std)
    # Centimetre scale: the default noise gives under a centimetre in x, y and about 1.5 cm in z.
    assert np.all(empirical_std < range_noise * 2.0)


def test_occluders_do_not_change_the_rf_error():
    with_occluders = _single_target()
    without = copy.deepcopy(with_occluders)
    without["occluders"] = []
    errors_a, _, missed_a = _errors(with_occluders, seed=4)
    errors_b, _, missed_b = _errors(without, seed=4)
    assert missed_a == missed_b
    np.testing.assert_allclose(errors_a, errors_b, atol=1e-6)


def test_missed_reads_and_multipath_outliers():
    errors, _, missed = _errors(_single_target(read_miss_rate=0.3))
    assert 0.2 * READS < missed < 0.4 * READS
    errors, _, _ = _errors(_single_target(outlier_rate=0.15, outlier_bias=[0.1, 0.4]))
    distances = np.linalg.norm(errors, axis=1)
    assert np.median(distances) < 0.03  # the robust loss keeps most reads at the centimetre scale
    assert np.max(distances) > 0.03  # and outliers do degrade some


def test_a_lifted_tags_estimate_follows_the_gripper():
    with load_world("single_target", seed=1) as world:
        rest = np.mean([world.rfid.locate(EPC).position for _ in range(20)], axis=0)
        assert np.linalg.norm(rest - world.ground_truth.tag_position(EPC)) < 0.02
        assert scripted_pick(world, "target", 0.0, lift=0.15)
        lifted_tool = world.robot.tool_pose()
        assert world.ground_truth.is_lifted(EPC)
        lifted = np.mean([world.rfid.locate(EPC).position for _ in range(20)], axis=0)
        assert np.linalg.norm(lifted - lifted_tool[:3, 3]) < 0.02
        assert lifted[2] - rest[2] == pytest.approx(0.15, abs=0.02)
        # Carry it sideways: the estimate moves along.
        world.robot.command_tool_pose(top_down_pose(lifted_tool[:3, 3] + [0.0, -0.2, 0.0], 0.0), linear=True)
        assert world.run_until_motion_done(8.0)
        moved = np.mean([world.rfid.locate(EPC).position for _ in range(20)], axis=0)
        assert moved[1] - lifted[1] == pytest.approx(-0.2, abs=0.02)

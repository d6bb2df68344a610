"""The RF lift test: the reads before the lift pin the tag's height poorly; the estimate the grasp aimed at helps."""

from __future__ import annotations

import numpy as np

from rfgrasp_bt.grasping.verification import fuse_with_scatter, moved_with_tool, with_prior
from rfgrasp_bt.interfaces import TagEstimate

EPC = "E200-TEST-VERIFY"
REST = np.array([0.30, 0.10, 0.02])
LIFT = np.array([0.0, 0.0, 0.13])
Triple = tuple[float, float, float]


def _reads(centre: np.ndarray, offsets: list[Triple], std: Triple) -> list[TagEstimate]:
    covariance = np.diag(np.square(std))
    return [TagEstimate(EPC, centre + np.array(offset), covariance) for offset in offsets]


def _close_reads() -> list[TagEstimate]:
    """Four reads while the jaws close: xy within a centimetre, z scattered over 17 cm (the antennas lie low)."""
    offsets = [(0.005, -0.004, 0.09), (-0.006, 0.003, -0.08), (0.002, 0.006, 0.05), (-0.003, -0.005, -0.06)]
    return _reads(REST, offsets, (0.01, 0.01, 0.03))


def _after_reads(centre: np.ndarray) -> list[TagEstimate]:
    offsets = [(0.004, 0.002, 0.02), (-0.005, -0.003, -0.015), (0.001, 0.004, 0.01), (-0.002, -0.004, -0.02)]
    return _reads(centre, offsets, (0.01, 0.01, 0.02))


def _prior() -> TagEstimate:
    """The servo's estimate of the tag at rest before the grasp: many reads, fused."""
    return TagEstimate(EPC, REST + np.array([0.003, -0.002, 0.008]), np.diag(np.square([0.005, 0.005, 0.012])))


def test_a_lift_the_close_reads_cannot_tell_from_rest_is_confirmed_with_the_estimate_aimed_at() -> None:
    before, after = fuse_with_scatter(_close_reads()), fuse_with_scatter(_after_reads(REST + LIFT))
    alone = moved_with_tool(before, after, LIFT)
    assert not alone.moved_with_tool and alone.static_distance <= alone.threshold, "alone: as likely at rest"
    test = moved_with_tool(with_prior(before, _prior()), after, LIFT)
    assert test.moved_with_tool, test.describe()


def test_a_tag_at_rest_still_did_not_move_with_the_estimate_aimed_at() -> None:
    before, after = fuse_with_scatter(_close_reads()), fuse_with_scatter(_after_reads(REST))
    assert not moved_with_tool(with_prior(before, _prior()), after, LIFT).moved_with_tool


def test_an_estimate_the_grasp_moved_away_from_is_left_out() -> None:
    """The descending fingers pushed the tag 10 cm: the estimate from before the grasp no longer describes it."""
    before = fuse_with_scatter(_close_reads())
    pushed = TagEstimate(EPC, REST + np.array([0.10, 0.0, 0.0]), np.diag(np.square([0.005, 0.005, 0.012])))
    assert with_prior(before, pushed) is before
    assert with_prior(before, None) is before

"""The RF lift test: the reads before the lift pin the tag's height poorly; the estimate the grasp aimed at helps."""

from __future__ import annotations

import numpy as np

from rfgrasp_bt.grasping.verification import (
    FusedEstimate,
    agreeing_reads,
    fuse_with_scatter,
    moved_with_tool,
    with_prior,
)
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


def test_reads_just_inside_one_band_and_just_outside_the_other_are_no_decisive_lift() -> None:
    """Stress multi_pile seed 1089: three of five reads after the lift put the tag 8 cm up and 6 cm aside, 3.2 from
    the tool's displacement and 3.5 from rest (band 3.4), while the jaws held a heap item beside the target at rest.
    Both bands' verdicts nearly fit: the verdict is no decisive lift (the skill reads on), where a clear lift is."""
    spread = (0.029**2 / 2) * np.eye(3)
    before = FusedEstimate(REST, spread, 5)
    lift = np.array([0.0, 0.0, 0.15])
    marginal = moved_with_tool(before, FusedEstimate(REST + np.array([0.062, -0.006, 0.08]), spread, 5), lift)
    assert marginal.follow_distance <= marginal.threshold < marginal.static_distance, marginal.describe()
    assert marginal.moved_with_tool and not marginal.decisive
    clear = moved_with_tool(before, FusedEstimate(REST + np.array([0.01, -0.01, 0.135]), spread, 5), lift)
    assert clear.moved_with_tool and clear.decisive, clear.describe()
    at_rest = moved_with_tool(before, FusedEstimate(REST + np.array([0.01, -0.01, 0.0]), spread, 5), lift)
    assert not at_rest.moved_with_tool and at_rest.decisive, at_rest.describe()


def test_an_estimate_the_grasp_moved_away_from_is_left_out() -> None:
    """The descending fingers pushed the tag 10 cm: the estimate from before the grasp no longer describes it."""
    before = fuse_with_scatter(_close_reads())
    pushed = TagEstimate(EPC, REST + np.array([0.10, 0.0, 0.0]), np.diag(np.square([0.005, 0.005, 0.012])))
    assert with_prior(before, pushed) is before
    assert with_prior(before, None) is before


def _read(position: Triple, std: Triple) -> TagEstimate:
    return TagEstimate(EPC, np.array(position), np.diag(np.square(std)))


#: Stress suite, multi_pile seed 314, a neighbour lifted 15 cm: the target's reads (simulated reader, 17.5 %
#: multipath per antenna) while the jaws closed, the estimate the grasp aimed at, and the four reads after the lift.
CLOSING_314 = [
    _read((-0.251, -0.289, 0.038), (0.006, 0.006, 0.012)),
    _read((-0.171, -0.403, 0.230), (0.007, 0.009, 0.008)),
    _read((-0.259, -0.285, 0.037), (0.006, 0.005, 0.012)),
    _read((-0.243, -0.288, 0.053), (0.006, 0.005, 0.011)),
]
AIMED_AT_314 = _read((-0.250, -0.294, 0.025), (0.005, 0.004, 0.010))
AFTER_314 = [
    _read((-0.210, -0.228, 0.279), (0.008, 0.010, 0.012)),
    _read((-0.163, -0.179, 0.398), (0.007, 0.008, 0.008)),
    _read((-0.329, -0.377, 0.338), (0.009, 0.008, 0.007)),
    _read((-0.247, -0.298, 0.053), (0.009, 0.006, 0.028)),
]
LIFT_314 = np.array([0.0, 0.0, 0.15])


def _same(reads: list[TagEstimate], expected: list[TagEstimate]) -> bool:
    return [id(r) for r in reads] == [id(r) for r in expected]


def test_reads_after_the_lift_that_multipath_biased_each_its_own_way_do_not_pass_for_a_lift() -> None:
    before = with_prior(fuse_with_scatter(CLOSING_314), AIMED_AT_314)
    fooled = moved_with_tool(before, fuse_with_scatter(AFTER_314), LIFT_314)
    assert fooled.moved_with_tool, "all four reads fused: the tag at rest reads as lifted with the tool"
    assert len(agreeing_reads(AFTER_314)) == 1, "no two of the four agree: read on"
    more = [
        *AFTER_314,
        _read((-0.252, -0.291, 0.036), (0.007, 0.005, 0.011)),
        _read((-0.246, -0.297, 0.031), (0.006, 0.006, 0.012)),
    ]
    agreeing = agreeing_reads(more)
    assert _same(agreeing, more[3:])
    test = moved_with_tool(before, fuse_with_scatter(agreeing), LIFT_314)
    assert not test.moved_with_tool and test.static_distance <= test.threshold, test.describe()


def test_honest_reads_all_agree() -> None:
    assert len(agreeing_reads(_after_reads(REST))) == 4
    assert len(agreeing_reads(_close_reads())) == 4, "z scattered over 17 cm, 3 cm std: the slack keeps them"

"""Did the tag move with the gripper? A noise-aware test on RF estimates, never on ground truth.

Several reads before the lift and several after are each fused (information-weighted mean; the
covariance also takes the reads' scatter, so a reader whose covariance is optimistic does not make
the test over-confident); the reads before are joined by the estimate the grasp aimed at, where the two
agree (:func:`with_prior`). With ``d`` the tag's displacement, ``t`` the tool's and ``S`` the sum of
the two fused covariances, the tag moved with the tool when ``(d - t)^T S^-1 (d - t)`` is within the
chi-square(3) quantile at ``confidence`` *and* ``d^T S^-1 d`` is beyond it (it did move, so a lift
too short to tell apart from noise is not counted as a success). The verdict is ``decisive`` when the reads also
favour it over the other by :data:`DECISIVE_ODDS` (two Gaussians about ``t`` and about 0: the log of their
likelihood ratio is half the difference of the two squared distances). The follow test adds ``slack`` (m,
isotropic std) to ``S``: a held object may slip or swing a little in the jaws.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from ..interfaces import TagEstimate
from ..perception.rf_reads import OUTLIER_GATE, fuse_reads

__all__ = [
    "DECISIVE_ODDS",
    "FusedEstimate",
    "agreeing_reads",
    "fuse_with_scatter",
    "with_prior",
    "MoveTest",
    "moved_with_tool",
]

#: How much likelier (likelihood ratio) the reads after a lift must make one verdict than the other for it to be
#: decisive. Just inside one chi-square band and just outside the other is not: stress multi_pile seed 1089, three of
#: five reads put the tag 8 cm up and 6 cm aside (3.2 from the tool's displacement, 3.5 from rest, band 3.4; odds
#: 2.7), the jaws held a heap item beside the target at rest, and the tree ended as if it held the target; read on,
#: eight reads said rest. The same odds came of 16 reads of a target the jaws did hold, 7.5 cm up after a 15 cm lift
#: (multi_pile 1106: the reader's height is its weakest axis), so reading on ends, at its limit, with the bands'
#: verdict.
DECISIVE_ODDS = 100.0
#: Isotropic std (m) added to each read's covariance when two reads are compared: a reader's covariance
#: leaves out model error (antenna calibration, the tag's orientation), and honest reads must still agree.
AGREEMENT_SLACK = 0.02


@dataclass(frozen=True)
class FusedEstimate:
    position: np.ndarray
    covariance: np.ndarray
    reads: int


def fuse_with_scatter(estimates: list[TagEstimate]) -> FusedEstimate:
    """Information-weighted fusion of several reads, widened by their sample scatter, after the reads a
    multipath reflection biased are dropped (:func:`~rfgrasp_bt.perception.rf_reads.fuse_reads`' gate).

    Without the gate, reads taken after a lift that multipath pushed upward (four of the six antennas sit
    below the table, and multipath only lengthens paths) moved the mean 14 cm up with the tool while the
    tag lay still (stress suite, multi_pile seed 22), and the test took a neighbour for the target.
    """
    if not estimates:
        raise ValueError("no RF estimates to fuse")
    gated = fuse_reads(estimates)
    covariance = gated.covariance
    if len(estimates) >= 3:
        scatter = np.cov(np.stack([e.position for e in estimates]).T) / len(estimates)
        covariance = covariance + scatter
    return FusedEstimate(np.asarray(gated.position, float), covariance, len(estimates))


def agreeing_reads(estimates: list[TagEstimate], slack: float = AGREEMENT_SLACK) -> list[TagEstimate]:
    """The largest set of reads that agree pairwise (squared Mahalanobis distance of their difference within
    :data:`~rfgrasp_bt.perception.rf_reads.OUTLIER_GATE`, each covariance widened by ``slack``), in read order.

    Multipath biases whole reads, each its own way, and the reader's covariance of a biased read is as tight as
    any: three of four reads after a lift lay 25-37 cm above a tag at rest, and their fusion read as a 17.5 cm
    lift with the tool (stress suite, multi_pile seed 314), where :func:`fuse_with_scatter`'s gate cannot tell
    which reads are biased when most are. Reads of a tag where it is agree with each other; biased ones scatter.
    Greedy from each read in turn (add the nearest reads that agree with every member): exact for the handful
    of reads a verification takes, where clusters are far apart.
    """
    n = len(estimates)
    widen = 2 * slack**2 * np.eye(3)
    agree = np.eye(n, dtype=bool)
    distance = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            d = estimates[i].position - estimates[j].position
            distance[i, j] = distance[j, i] = float(
                d @ np.linalg.solve(estimates[i].covariance + estimates[j].covariance + widen, d)
            )
            agree[i, j] = agree[j, i] = distance[i, j] <= OUTLIER_GATE
    best: list[int] = []
    for seed in range(n):
        members = [seed]
        for j in np.argsort(distance[seed], kind="stable"):
            if j != seed and all(agree[j, m] for m in members):
                members.append(int(j))
        if len(members) > len(best):
            best = members
    return [estimates[i] for i in sorted(best)]


def with_prior(fused: FusedEstimate, prior: TagEstimate | None) -> FusedEstimate:
    """``fused`` (the reads taken while the jaws closed) with ``prior`` (the tag's reads at rest before the grasp,
    fused) folded in, where the two agree within :data:`~rfgrasp_bt.perception.rf_reads.OUTLIER_GATE`.

    A few reads pin the tag's height poorly (the antennas lie near the table: 9 cm of spread in z from four
    reads, stress single_target seed 103), and a lift is a move in z: with only those reads a 13 cm lift could
    not be told from rest, and the target itself was set aside four times. A prior that disagrees (the
    descending fingers pushed the tag) is left out.
    """
    if prior is None:
        return fused
    d = fused.position - prior.position
    if float(d @ np.linalg.solve(fused.covariance + prior.covariance, d)) > OUTLIER_GATE:
        return fused
    information = np.linalg.inv(fused.covariance) + np.linalg.inv(prior.covariance)
    covariance = np.linalg.inv(information)
    position = covariance @ (
        np.linalg.solve(fused.covariance, fused.position) + np.linalg.solve(prior.covariance, prior.position)
    )
    return FusedEstimate(position, covariance, fused.reads + 1)


@dataclass(frozen=True)
class MoveTest:
    moved_with_tool: bool
    follow_distance: float  # Mahalanobis distance of (tag displacement - tool displacement)
    static_distance: float  # Mahalanobis distance of the tag displacement from zero
    threshold: float  # the distance (sqrt of the chi-square quantile) both are compared with
    decisive: bool  # the reads favour the verdict over the other by DECISIVE_ODDS
    tag_displacement: np.ndarray
    tool_displacement: np.ndarray

    @property
    def settled(self) -> bool:
        """Whether more reads are not worth taking: the verdict is decisive, and "no lift" does not come with the
        reads inside the tool's band too (both bands fit)."""
        both_fit = not self.moved_with_tool and self.follow_distance <= self.threshold
        return self.decisive and not both_fit

    def describe(self) -> str:
        verdict = "moved with the gripper" if self.moved_with_tool else "did not move with the gripper"
        return (
            f"tag {verdict}: displacement {np.round(self.tag_displacement, 3).tolist()} m vs tool "
            f"{np.round(self.tool_displacement, 3).tolist()} m (Mahalanobis {self.follow_distance:.1f} from the "
            f"tool's, {self.static_distance:.1f} from rest; threshold {self.threshold:.1f})"
        )


def moved_with_tool(
    before: FusedEstimate,
    after: FusedEstimate,
    tool_displacement: np.ndarray,
    confidence: float = 0.99,
    slack: float = 0.01,
) -> MoveTest:
    d = after.position - before.position
    t = np.asarray(tool_displacement, float)
    noise = before.covariance + after.covariance
    follow_information = np.linalg.inv(noise + slack**2 * np.eye(3))
    follow = float(np.sqrt((d - t) @ follow_information @ (d - t)))
    static = float(np.sqrt(d @ np.linalg.inv(noise) @ d))
    threshold = float(np.sqrt(chi2.ppf(confidence, df=3)))
    moved = follow <= threshold and static > threshold
    odds = (static**2 - follow**2) / 2  # log-likelihood ratio of moved with the tool over at rest
    decisive = bool((odds if moved else -odds) >= np.log(DECISIVE_ODDS))
    return MoveTest(moved, follow, static, threshold, decisive, d, t)

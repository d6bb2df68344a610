"""Reads of RFID tags: collecting localisation rounds, fusing them robustly, matching tag attributes.

A single read carries centimetre-scale noise and may be missed; several reads fused by
:func:`fuse_reads` are what the servo, the grasp and the place checks use.
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Real
from typing import Any

import numpy as np

from ..interfaces import RFIDReader, TagEstimate

__all__ = ["OUTLIER_GATE", "TagReadings", "fuse_reads", "attributes_match", "tag_follows_tool"]


#: Squared Mahalanobis distance (3 dof, 99.9 %) past which a read disagrees with the others.
OUTLIER_GATE = 16.27


def _information_fusion(estimates: Sequence[TagEstimate]) -> tuple[np.ndarray, np.ndarray]:
    information = np.zeros((3, 3))
    weighted = np.zeros(3)
    for estimate in estimates:
        inv = np.linalg.inv(estimate.covariance + 1e-12 * np.eye(3))
        information += inv
        weighted += inv @ estimate.position
    covariance = np.linalg.inv(information)
    return covariance @ weighted, covariance


def fuse_reads(estimates: Sequence[TagEstimate]) -> TagEstimate:
    """Inverse-covariance weighted mean of reads of one tag, robust to multipath and honest about spread.

    A read whose squared Mahalanobis distance from the fusion of the others exceeds
    :data:`OUTLIER_GATE` is dropped (worst first, while three or more remain): multipath biases whole
    reads, and one biased read would drag every later grasp to the same wrong spot. When the kept reads
    scatter more than their covariances say (a reader whose noise model is optimistic), the covariance
    is scaled by the mean squared normalised residual per degree of freedom (the variance of unit weight).
    """
    kept = list(estimates)
    position, covariance = _information_fusion(kept)
    while len(kept) >= 3:
        informations = [np.linalg.inv(e.covariance + 1e-12 * np.eye(3)) for e in kept]
        total = sum(informations)
        weighted = sum(info @ e.position for info, e in zip(informations, kept, strict=True))
        distances = []
        for info, estimate in zip(informations, kept, strict=True):
            others_covariance = np.linalg.inv(total - info)  # the fusion of all the other reads
            d = estimate.position - others_covariance @ (weighted - info @ estimate.position)
            distances.append(float(d @ np.linalg.solve(estimate.covariance + others_covariance, d)))
        worst = int(np.argmax(distances))
        if distances[worst] <= OUTLIER_GATE:
            break
        kept.pop(worst)
        position, covariance = _information_fusion(kept)
    if len(kept) >= 3:
        residuals = [e.position - position for e in kept]
        unit = sum(float(r @ np.linalg.solve(e.covariance, r)) for r, e in zip(residuals, kept, strict=True))
        covariance = covariance * max(1.0, unit / (3.0 * (len(kept) - 1)))
    last = estimates[-1]
    return TagEstimate(
        epc=last.epc,
        position=position,
        covariance=covariance,
        time=last.time,
        antennas_used=max(e.antennas_used for e in kept),
    )


class TagReadings:
    """Collects one localisation round per call of :meth:`read` until enough reads or rounds are in."""

    def __init__(self, epc: str, reads: int, max_rounds: int) -> None:
        self.epc = epc
        self.reads = reads
        self.max_rounds = max_rounds
        self.rounds = 0
        self.estimates: list[TagEstimate] = []

    def read(self, reader: RFIDReader) -> None:
        self.rounds += 1
        estimate = reader.locate(self.epc)
        if estimate is not None:
            self.estimates.append(estimate)

    @property
    def complete(self) -> bool:
        return len(self.estimates) >= self.reads or self.rounds >= self.max_rounds

    def fused(self) -> TagEstimate | None:
        return fuse_reads(self.estimates) if self.estimates else None

    def describe_miss(self) -> str:
        return f"tag '{self.epc}' was not read in {self.rounds} localisation rounds"


def _numbers(value: Any) -> list[float] | None:
    if isinstance(value, Real) and not isinstance(value, bool):
        return [float(value)]
    if (
        isinstance(value, list | tuple)
        and value
        and all(isinstance(v, Real) and not isinstance(v, bool) for v in value)
    ):
        return [float(v) for v in value]
    return None


def attributes_match(attributes: dict[str, Any], query: dict[str, Any], tolerance: float) -> bool:
    """Whether every queried attribute is present and equal (numbers and dimensions within ``tolerance``)."""
    for key, wanted in query.items():
        if key not in attributes:
            return False
        have = attributes[key]
        wanted_numbers, have_numbers = _numbers(wanted), _numbers(have)
        if wanted_numbers is not None and have_numbers is not None:
            if len(wanted_numbers) != len(have_numbers):
                return False
            if any(abs(w - h) > tolerance for w, h in zip(wanted_numbers, have_numbers, strict=True)):
                return False
        elif have != wanted:
            return False
    return True


def tag_follows_tool(
    estimate: TagEstimate,
    tool_position: np.ndarray,
    reach: float,
    min_lift: float,
    before: TagEstimate | None = None,
    min_rise: float = 0.05,
) -> bool:
    """Whether an RF estimate says the tag hangs in the gripper: close to the tool and off the table.

    A confirmation, so noise makes it harder, not easier: the estimate must lie within ``reach`` of the
    tool and ``min_lift`` above the table with nothing added for its spread. An estimate's position can
    be biased (a multipath outlier put one 15 cm above a tag lying on the table, next to a tool that had
    lifted nothing), and a bias moves with the geometry, not with the tag: with ``before`` (the tag's
    estimate before the lift) the tag must also have risen by ``min_rise`` since.
    """
    near = float(np.linalg.norm(estimate.position - tool_position)) <= reach
    lifted = float(estimate.position[2]) >= min_lift
    rose = before is None or float(estimate.position[2] - before.position[2]) >= min_rise
    return near and lifted and rose

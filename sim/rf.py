"""The simulated RFID micro-location reader: per-antenna ranges, then nonlinear least squares.

Model (per read of one tag): each antenna independently misses the tag with ``antenna_miss_rate``;
the others measure the range ``|p - a_i| + N(0, range_noise^2)``, plus, with ``outlier_rate``, a
multipath excess path length drawn from ``outlier_bias`` (multipath only ever lengthens a path).
The whole read fails with ``read_miss_rate``, or when fewer than ``min_antennas`` answer. The
position is solved with ``scipy.optimize.least_squares`` (trust-region reflective, bounded to the
cell), dropping antennas whose residual exceeds four standard deviations (multipath), and the
covariance is the Gauss-Newton one, ``range_noise^2 (J^T J)^-1`` over the antennas kept. RF passes
through boxes, dividers and covers, so nothing in the scene changes the error: the model never looks
at the scene, only at the tag's true position.

Default antennas: six around the table edges, two at table level and four lower on the reader's
stands (5 to 30 cm below the table top). A flat layout would leave height unobservable
(about 0.1-0.2 m standard deviation in z for tags on the table); the lowered antennas bring it to
the centimetre scale. This height spread is our simplification, not the paper's geometry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from rfgrasp_bt.interfaces import TagEstimate, TagInfo

__all__ = ["DEFAULT_ANTENNAS", "RFModel", "RangeReader", "SimRFIDReader"]

DEFAULT_ANTENNAS: tuple[tuple[float, float, float], ...] = (
    (-0.45, -0.70, 0.0),
    (-0.45, 0.70, 0.0),
    (0.50, -0.70, -0.25),
    (0.50, 0.70, -0.25),
    (0.55, 0.0, -0.05),
    (-0.50, 0.0, -0.30),
)


@dataclass(frozen=True)
class RFModel:
    """Reader parameters; every one can be set from a scenario's ``rf:`` section."""

    antennas: tuple[tuple[float, float, float], ...] = DEFAULT_ANTENNAS
    range_noise: float = 0.01  # m, per-antenna standard deviation
    antenna_miss_rate: float = 0.05
    read_miss_rate: float = 0.0
    outlier_rate: float = 0.0
    outlier_bias: tuple[float, float] = (0.05, 0.30)  # m, uniform excess path
    min_antennas: int = 4
    #: Search box for the solver (x, y, z lows and highs): the cell around the table.
    bounds: tuple[tuple[float, float, float], tuple[float, float, float]] = ((-1.0, -1.0, -0.2), (1.0, 1.0, 1.0))


@dataclass
class RangeReader:
    """Measures ranges to a point and solves for it; knows nothing about scenes or objects."""

    model: RFModel
    rng: np.random.Generator
    antennas: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.antennas = np.asarray(self.model.antennas, dtype=float).reshape(-1, 3)

    def measure(self, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(antenna indices that answered, their measured ranges)."""
        m = self.model
        answered = self.rng.random(len(self.antennas)) >= m.antenna_miss_rate
        true = np.linalg.norm(self.antennas - position, axis=1)
        ranges = true + self.rng.normal(0.0, m.range_noise, len(true))
        outliers = self.rng.random(len(true)) < m.outlier_rate
        ranges = ranges + outliers * self.rng.uniform(*m.outlier_bias, len(true))
        idx = np.flatnonzero(answered)
        return idx, ranges[idx]

    def solve(self, idx: np.ndarray, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Least-squares position, its covariance and the number of antennas kept.

        Multipath only lengthens paths, and a long range pulls the solution away: while a residual
        exceeds four standard deviations and more than ``min_antennas`` remain, the worst antenna
        is dropped and the position re-solved (iterative outlier rejection).
        """
        m = self.model
        low, high = np.asarray(m.bounds[0]), np.asarray(m.bounds[1])
        anchors, measured = self.antennas[idx], np.asarray(ranges, dtype=float)
        start = np.clip(np.array([0.0, 0.0, 0.1]), low, high)

        def jacobian(p: np.ndarray, a: np.ndarray) -> np.ndarray:
            d = p - a
            return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)

        while True:
            sol = least_squares(
                lambda p, a=anchors, r=measured: np.linalg.norm(a - p, axis=1) - r,
                start,
                jac=lambda p, a=anchors, r=measured: jacobian(p, a),
                bounds=(low, high),
                method="trf",
            )
            worst = int(np.argmax(np.abs(sol.fun)))
            if abs(sol.fun[worst]) <= 4 * m.range_noise or len(anchors) <= m.min_antennas:
                break
            anchors, measured = np.delete(anchors, worst, axis=0), np.delete(measured, worst)
            start = sol.x
        J = jacobian(sol.x, anchors)
        covariance = m.range_noise**2 * np.linalg.pinv(J.T @ J)
        return sol.x, covariance, len(anchors)

    def locate(self, position: np.ndarray) -> tuple[np.ndarray, np.ndarray, int] | None:
        """One read of a tag at ``position``: (estimate, covariance, antennas used) or None."""
        if self.rng.random() < self.model.read_miss_rate:
            return None
        idx, ranges = self.measure(np.asarray(position, dtype=float))
        if len(idx) < self.model.min_antennas:
            return None
        return self.solve(idx, ranges)


class SimRFIDReader:
    """:class:`rfgrasp_bt.interfaces.RFIDReader` over the simulated tags.

    ``tag_positions`` returns each tag's true world position (tags ride on their objects, so a
    lifted tag moves with the gripper); ``clock`` gives the time stamp of each estimate.
    ``on_estimate`` lets the world log estimates to rerun.
    """

    def __init__(
        self,
        model: RFModel,
        rng: np.random.Generator,
        tags: dict[str, dict],
        tag_positions: Callable[[], dict[str, np.ndarray]],
        clock: Callable[[], float],
        on_estimate: Callable[[TagEstimate], None] | None = None,
    ) -> None:
        self.model = model
        self._reader = RangeReader(model, rng)
        self._tags = tags
        self._tag_positions = tag_positions
        self._clock = clock
        self._on_estimate = on_estimate

    @property
    def antennas(self) -> np.ndarray:
        """Antenna positions (n, 3), world frame: a deployment knows them from calibration."""
        return self._reader.antennas.copy()

    def inventory(self) -> list[TagInfo]:
        tags = []
        for epc, attributes in self._tags.items():
            if self._reader.rng.random() >= self.model.read_miss_rate:
                tags.append(TagInfo(epc=epc, attributes=dict(attributes)))
        return tags

    def locate(self, epc: str) -> TagEstimate | None:
        if epc not in self._tags:
            return None
        result = self._reader.locate(self._tag_positions()[epc])
        if result is None:
            return None
        position, covariance, used = result
        estimate = TagEstimate(
            epc=epc, position=position, covariance=covariance, time=self._clock(), antennas_used=used
        )
        if self._on_estimate is not None:
            self._on_estimate(estimate)
        return estimate

"""RF localisation from per-antenna phase over frequency hops: ranges, then weighted multilateration.

Method (frequency-domain phase difference of arrival, FD-PDOA: Nikitin et al., "Phase based spatial
identification of UHF RFID tags", IEEE RFID 2010; Povalac and Sebesta, "Phase difference of arrival
distance estimation for RFID tags in frequency domain", IEEE RFID-TA 2011):

1. A backscattered read on carrier ``f`` at antenna ``i`` has phase
   ``theta = 4 pi f d_i / c + theta_0  (mod 2 pi)``, where ``d_i`` is the one-way path (antenna to tag)
   and ``theta_0`` collects the tag's and the reader's fixed offsets. Per antenna, reads are grouped
   by channel (circular mean), sorted by frequency and unwrapped (adjacent channels 0.5 MHz apart turn
   the phase by 0.02 rad per metre: far from pi), and a least-squares line gives the slope
   ``d theta / d f = 4 pi d_i / c``, so ``d_i = c / (4 pi) * slope`` with no need to know ``theta_0``.
   The cable and reader delay appear as a constant extra path, the antenna's calibrated
   ``range_offset`` (subtracted). Reads below ``min_rssi_dbm`` are dropped (too close to the noise).
   The range's standard deviation follows from the phase noise ``sigma``,
   ``c / (4 pi) * sigma / sqrt(sum_k n_k (f_k - f_mean)^2)``, with the cell's ``range_floor`` added in
   quadrature (the error more reads do not average out: multipath, antenna phase centre, calibration).
2. The tag position minimises ``sum_i ((|p - a_i| - d_i) / sigma_i)^2`` (trust-region least squares,
   bounded to the cell); while a normalised residual exceeds 4 and more than four antennas remain,
   the worst antenna is dropped (multipath lengthens paths). The covariance is the Gauss-Newton
   ``(J^T W J)^-1``.

What it does not model: the pi phase ambiguity some readers add per read, and multipath within an
antenna's channel set (it biases that antenna's slope, which step 2 may reject).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from rfgrasp_bt.interfaces import TagEstimate

from .cell import RFIDCell
from .llrp import TagRead

__all__ = ["SPEED_OF_LIGHT", "AntennaRange", "channel_frequency", "antenna_ranges", "multilaterate", "PhaseLocalizer"]

SPEED_OF_LIGHT = 299_792_458.0
_RANGE_PER_SLOPE = SPEED_OF_LIGHT / (4 * math.pi)
#: Channels one antenna needs for a slope (a line through fewer is noise-dominated).
MIN_CHANNELS = 4
MIN_ANTENNAS = 4


@dataclass(frozen=True)
class AntennaRange:
    antenna: int
    range: float  # m, one way, offset removed
    std: float  # m
    channels: int


def channel_frequency(channel: int, cell: RFIDCell) -> float:
    """Carrier frequency (Hz) of a hop table's 1-based channel index."""
    return (cell.channel_first_mhz + (channel - 1) * cell.channel_step_mhz) * 1e6


def antenna_ranges(reads: Iterable[TagRead], cell: RFIDCell) -> list[AntennaRange]:
    """One range per antenna with at least :data:`MIN_CHANNELS` channels read above the RSSI floor."""
    by_antenna: dict[int, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    for read in reads:
        if read.rssi >= cell.min_rssi_dbm:
            by_antenna[read.antenna][read.channel].append(read.phase)
    offsets = {a.id: a.range_offset for a in cell.antennas}
    ranges = []
    for antenna, channels in sorted(by_antenna.items()):
        if antenna not in offsets or len(channels) < MIN_CHANNELS:
            continue
        order = sorted(channels)
        f = np.array([channel_frequency(ch, cell) for ch in order])
        n = np.array([len(channels[ch]) for ch in order], dtype=float)
        phase = np.unwrap([float(np.angle(np.mean(np.exp(1j * np.asarray(channels[ch]))))) for ch in order])
        spread = float(np.sum(n * (f - np.average(f, weights=n)) ** 2))
        slope = float(np.polyfit(f, phase, 1, w=np.sqrt(n))[0])
        std = math.hypot(_RANGE_PER_SLOPE * cell.phase_noise / math.sqrt(spread), cell.range_floor)
        ranges.append(AntennaRange(antenna, _RANGE_PER_SLOPE * slope - offsets[antenna], std, len(order)))
    return ranges


def multilaterate(
    anchors: np.ndarray, ranges: np.ndarray, stds: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, int]:
    """Weighted least-squares position, its covariance, and the antennas kept (outliers dropped)."""
    low, high = bounds
    start = np.clip((low + high) / 2, low, high)
    while True:
        sol = least_squares(
            lambda p, a=anchors, r=ranges, s=stds: (np.linalg.norm(a - p, axis=1) - r) / s,
            start,
            bounds=(low, high),
            method="trf",
        )
        worst = int(np.argmax(np.abs(sol.fun)))
        if abs(sol.fun[worst]) <= 4.0 or len(anchors) <= MIN_ANTENNAS:
            break
        anchors, ranges, stds = (np.delete(v, worst, axis=0) for v in (anchors, ranges, stds))
        start = sol.x
    d = sol.x - anchors
    J = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9) / stds[:, None]
    return sol.x, np.linalg.pinv(J.T @ J), len(anchors)


class PhaseLocalizer:
    """Turns one read window of a tag into a :class:`~rfgrasp_bt.interfaces.TagEstimate` (or None)."""

    def __init__(self, cell: RFIDCell, bounds: tuple[np.ndarray, np.ndarray]) -> None:
        self.cell = cell
        self.bounds = bounds
        self._positions = {a.id: a.position for a in cell.antennas}

    def locate(self, epc: str, reads: Iterable[TagRead], time: float = 0.0) -> TagEstimate | None:
        ranges = antenna_ranges((r for r in reads if r.epc == epc.lower()), self.cell)
        if len(ranges) < MIN_ANTENNAS:
            return None
        anchors = np.array([self._positions[r.antenna] for r in ranges])
        position, covariance, used = multilaterate(
            anchors, np.array([r.range for r in ranges]), np.array([r.std for r in ranges]), self.bounds
        )
        return TagEstimate(epc=epc, position=position, covariance=covariance, time=time, antennas_used=used)

"""Per-antenna phase and RSSI reads synthesised from the simulator's RF model (``sim/rf.py``).

The simulator's reader model draws, per read and antenna, a range ``|p - a_i| + N(0, range_noise^2)``
(plus multipath excess with ``outlier_rate``), each antenna missing with ``antenna_miss_rate``. Here
the same geometry and the same per-antenna misses give an LLRP-style read window: for each answering
antenna, one read per channel of the hop table with phase ``4 pi f (d_i + offset_i) / c + theta_0 + noise``
(mod 2 pi), where one range error per antenna and window, ``N(0, range_noise^2)``, sits in ``d_i``
(as in the simulator: the error is the antenna's, not the channel's) and each read adds phase noise
``cell.phase_noise``; RSSI follows free-space two-way loss.
"""

from __future__ import annotations

import math

import numpy as np

from rfgrasp_bt.hw.cell import RFIDCell
from rfgrasp_bt.hw.rf_localization import SPEED_OF_LIGHT, channel_frequency
from rfgrasp_bt.sim.rf import RFModel

CHANNELS = 50  # the FCC hop table: 902.75 .. 927.25 MHz


def synthesise_reads(
    tags: dict[str, np.ndarray], cell: RFIDCell, model: RFModel, rng: np.random.Generator, channels: int = CHANNELS
) -> list[tuple[str, int, int, float, float]]:
    """One window's reads: (epc hex, antenna id, channel, phase rad, rssi dBm)."""
    reads = []
    for epc, position in tags.items():
        theta0 = rng.uniform(0, 2 * math.pi)  # the tag's and reader's fixed phase offset
        for antenna in cell.antennas:
            if rng.random() < model.antenna_miss_rate:
                continue
            d = float(np.linalg.norm(np.asarray(position) - antenna.position))
            d += rng.normal(0.0, model.range_noise)
            if rng.random() < model.outlier_rate:
                d += rng.uniform(*model.outlier_bias)
            rssi = -30.0 - 40.0 * math.log10(max(d, 0.05))
            for channel in range(1, channels + 1):
                f = channel_frequency(channel, cell)
                phase = 4 * math.pi * f * (d + antenna.range_offset) / SPEED_OF_LIGHT + theta0
                phase += rng.normal(0.0, cell.phase_noise)
                reads.append((epc, antenna.id, channel, phase % (2 * math.pi), rssi))
    return reads

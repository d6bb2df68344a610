"""The LLRP reader client against a loopback LLRP fake, and FD-PDOA localisation on synthesised reads."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest
from llrp_fake import FakeLLRPReader
from rf_reads import synthesise_reads

from rfgrasp_bt.hw.cell import parse_cell
from rfgrasp_bt.hw.llrp import LLRPReader, TagRead
from rfgrasp_bt.hw.rf_localization import PhaseLocalizer, antenna_ranges
from rfgrasp_bt.hw.rfid import LLRPRFIDReader
from rfgrasp_bt.interfaces import HardwareFault
from rfgrasp_bt.sim.rf import DEFAULT_ANTENNAS, RFModel

EPC = "e20000000000000000000001"


def cell(port: int = 5084, offsets: tuple[float, ...] = (0.0,) * 6, **rfid: object):
    antennas = [
        {"id": i + 1, "position": list(a), "range_offset": o}
        for i, (a, o) in enumerate(zip(DEFAULT_ANTENNAS, offsets, strict=True))
    ]
    doc = {
        "robot": {"host": "127.0.0.1"},
        "rfid": {
            "host": "127.0.0.1",
            "port": port,
            "antennas": antennas,
            "phase_noise": 0.05,
            "range_floor": 0.01,
            "tags": {"cup": {"epc": EPC, "category": "fragile"}},
            **rfid,
        },
    }
    return parse_cell(doc, "<test cell>")


def bounds(c):
    return c.workspace_low - 0.3, c.workspace_high + 0.3


def test_localisation_on_simulated_geometry_is_accurate_and_its_covariance_honest():
    """Reads from the simulator's antennas and noise model: cm-level error, Mahalanobis^2 about 3 (3 dof)."""
    c = cell()
    model = RFModel()
    rng = np.random.default_rng(0)
    localizer = PhaseLocalizer(c.rfid, bounds(c))
    errors, mahalanobis = [], []
    for _ in range(60):
        truth = np.array([rng.uniform(-0.35, 0.35), rng.uniform(-0.5, 0.5), rng.uniform(0.0, 0.15)])
        reads = [TagRead(*r, time=0.0) for r in synthesise_reads({EPC: truth}, c.rfid, model, rng)]
        estimate = localizer.locate(EPC, reads)
        assert estimate is not None
        error = estimate.position - truth
        errors.append(np.linalg.norm(error))
        mahalanobis.append(error @ np.linalg.solve(estimate.covariance, error))
    assert np.median(errors) < 0.04
    assert 1.5 < np.mean(mahalanobis) < 4.5


def test_cable_offsets_are_calibrated_out_and_weak_reads_dropped():
    offsets = (2.5, 1.0, 3.0, 0.5, 2.0, 1.5)  # metres of extra electrical path per antenna
    c = cell(offsets=offsets)
    rng = np.random.default_rng(1)
    truth = np.array([0.1, -0.2, 0.05])
    reads = [TagRead(*r, time=0.0) for r in synthesise_reads({EPC: truth}, c.rfid, RFModel(antenna_miss_rate=0), rng)]
    ranges = antenna_ranges(reads, c.rfid)
    true_ranges = [np.linalg.norm(truth - np.asarray(a)) for a in DEFAULT_ANTENNAS]
    assert [r.antenna for r in ranges] == [1, 2, 3, 4, 5, 6]
    assert np.allclose([r.range for r in ranges], true_ranges, atol=0.05)
    strict = cell(offsets=offsets, min_rssi_dbm=-10.0)  # every synthesised read is weaker than -10 dBm
    assert antenna_ranges(reads, strict.rfid) == []
    assert PhaseLocalizer(strict.rfid, bounds(strict)).locate(EPC, reads) is None


def test_reader_client_localises_a_tag_over_llrp_on_loopback():
    rng = np.random.default_rng(2)
    truth = np.array([0.05, 0.1, 0.02])
    c0 = cell()
    fake = FakeLLRPReader(lambda: synthesise_reads({EPC: truth}, c0.rfid, RFModel(), rng))
    try:
        c = cell(port=fake.port)
        reader = LLRPRFIDReader(LLRPReader("127.0.0.1", (1, 2, 3, 4, 5, 6), port=fake.port), c, time.monotonic)
        assert [(t.epc, t.attributes) for t in reader.inventory()] == [("cup", {"epc": EPC, "category": "fragile"})]
        estimate = reader.locate("cup")
        assert estimate is not None and estimate.epc == "cup"
        assert np.linalg.norm(estimate.position - truth) < 0.08
        assert reader.locate("absent") is None
        reader.close()
        # the messages the client sent: IMPINJ_ENABLE_EXTENSIONS, DELETE, ADD, ENABLE, then START/STOP
        # per window, CLOSE_CONNECTION
        assert fake.received == [1023, 21, 20, 24, 22, 23, 22, 23, 22, 23, 14]
    finally:
        fake.close()


@pytest.mark.parametrize("failure", ["silent", "dropped"])
def test_a_reader_that_stops_answering_or_drops_the_connection_is_a_fault_not_a_hang(failure):
    fake = FakeLLRPReader(lambda: [])
    try:
        reader = LLRPReader("127.0.0.1", (1, 2, 3, 4), port=fake.port, timeout=0.5)
        if failure == "silent":
            fake.stop_answering = True
        else:
            fake.drop()
        started = time.monotonic()
        with pytest.raises(HardwareFault, match="did not answer|lost connection"):
            reader.read(0.1)
        assert time.monotonic() - started < 2.0
    finally:
        fake.close()


def test_a_reader_busy_with_another_client_refuses_with_the_reason():
    fake = FakeLLRPReader(lambda: [])
    fake.connection_status = 1  # LLRP: failed, a reader-initiated connection already exists
    try:
        with pytest.raises(HardwareFault, match="refused the connection: Failed .a Reader initiated connection"):
            LLRPReader("127.0.0.1", (1,), port=fake.port, timeout=0.5)
    finally:
        fake.close()


def test_no_reader_at_the_address_is_a_fault_naming_it():
    with socket.socket() as unused:  # bound, never listening: connections to it are refused
        unused.bind(("127.0.0.1", 0))
        port = unused.getsockname()[1]
    with pytest.raises(HardwareFault, match=f"cannot connect to the LLRP reader at 127.0.0.1:{port}"):
        LLRPReader("127.0.0.1", (1,), port=port, timeout=0.5)

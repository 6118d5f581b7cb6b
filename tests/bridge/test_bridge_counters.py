"""Counters: the latency histogram's percentiles against exact order statistics, and the
snapshot's shape."""

from __future__ import annotations

import math
import random

import pytest
from bridge_helpers import actuator, sensor

from hil_bridge import MavLink, memory_pair
from hil_bridge.counters import LatencyHistogram, LinkCountersSnapshot


def _nearest_rank(values: list[int], p: float) -> float:
    s = sorted(values)
    return s[max(1, math.ceil(len(s) * p / 100)) - 1]


def test_percentiles_are_exact_to_100ns_below_409us():
    # GIVEN 10,000 latencies between 1 and 400 µs in whole 100 ns steps
    rng = random.Random(5)
    values = [rng.randrange(10, 4000) * 100 for _ in range(10_000)]
    h = LatencyHistogram()
    for v in values:
        h.record_ns(v)
    # THEN p50 and p99 equal the nearest-rank order statistics exactly
    for p in (50.0, 99.0, 100.0):
        assert h.percentiles_us((p,))[0] == _nearest_rank(values, p) / 1000.0
    assert h.max_ns == max(values) and h.count == 10_000
    assert h.mean_us == pytest.approx(sum(values) / len(values) / 1000.0)


def test_percentiles_above_409us_are_within_0_05_percent():
    # GIVEN latencies from 0.5 ms to 2 s (log-uniform)
    rng = random.Random(6)
    values = [int(10 ** rng.uniform(5.7, 9.3)) for _ in range(20_000)]
    h = LatencyHistogram()
    for v in values:
        h.record_ns(v)
    for p in (1.0, 50.0, 99.0):
        exact = _nearest_rank(values, p) / 1000.0
        assert h.percentile_us(p) == pytest.approx(exact, rel=5e-4)


def test_empty_histogram_reports_nan_and_bad_percentile_is_refused():
    h = LatencyHistogram()
    assert math.isnan(h.percentile_us(50.0)) and math.isnan(h.mean_us)
    with pytest.raises(ValueError, match="percentile"):
        h.percentile_us(101.0)


def test_merge_adds_two_distributions():
    a, b = LatencyHistogram(), LatencyHistogram()
    for v in (1000, 2000, 3000):
        a.record_ns(v)
    for v in (4000, 5_000_000):
        b.record_ns(v)
    a.merge(b)
    assert a.count == 5 and a.max_ns == 5_000_000 and a.min_ns == 1000
    assert a.percentile_us(60.0) == 3.0


def test_snapshot_is_frozen_and_formats_what_happened():
    x, y = memory_pair()
    tx, rx = MavLink(x, 1, 200), MavLink(y, 1, 1)
    tx.send(sensor(1))
    tx.transport.send(b"\x00garbage")
    rx.recv(0.0)
    rx.recv(0.0)
    snap = rx.counters.snapshot()
    assert isinstance(snap, LinkCountersSnapshot)
    with pytest.raises(AttributeError):
        snap.frames_in = 5  # frozen
    assert snap.frames_in == 1 and snap.bytes_skipped == 8
    d = snap.as_dict()
    assert d["frames_in"] == 1 and "signature_rejects" in d and "parse_errors" in d
    text = snap.format("veh")
    assert text.startswith("veh: in 1 frames") and "bytes_skipped 8" in text
    assert actuator(1).armed


@pytest.mark.parametrize("fast", [True, False], ids=["one-frame-reads", "parser"])
def test_seq_lost_counts_real_losses_once_and_a_reordered_frame_not_at_all(fast):
    # GIVEN a sender's frames with sequence numbers 0..9, delivered as 0 1 3 2 4 4 6 7 8 9:
    # 3 before 2 (reordered), 4 twice (duplicated), 5 never (lost)
    a, b = memory_pair()
    tx, rx = MavLink(a, 1, 200), MavLink(b, 1, 1)
    frames = [tx.encoder.encode(sensor(1000 * (i + 1))) for i in range(10)]
    order = [0, 1, 3, 2, 4, 4, 6, 7, 8, 9]
    # WHEN received one frame a read (the fast path) or two frames a read (the parser)
    if fast:
        for i in order:
            tx.send_frame(frames[i])
            rx.recv(0.0)
    else:
        for i in range(0, len(order), 2):
            tx.send_frames([frames[order[i]], frames[order[i + 1]]])
            rx.recv(0.0)
    # THEN one frame is lost (5), not three (the late 2, and 4 again after it)
    snap = rx.counters.snapshot()
    assert snap.frames_in == 10 and snap.seq_lost == 1

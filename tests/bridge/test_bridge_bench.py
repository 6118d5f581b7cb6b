"""The bench's plumbing (not its speed): figures come back under their keys and every peer
process it started is gone afterwards."""

from __future__ import annotations

import math
import os
from pathlib import Path

from hil_bridge import bench


def _children() -> list[int]:
    me = os.getpid()
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == me:
            out.append(int(stat.parent.name))
    return out


def test_two_process_figures_have_their_keys_and_stop_their_peers():
    # GIVEN a short UDP measurement WHEN it returns
    before = set(_children())
    figures = bench.two_process_figures("udp", ticks=200, rounds=1)
    # THEN every key is there with a positive finite value, and no peer process is left
    for key in ("bridge_udp_us", "pingpong_udp_us", "bridge_udp_ratio", "bridge_udp_rtt_p50_us"):
        assert math.isfinite(figures[key]) and figures[key] > 0, key
    assert figures["bridge_udp_ratio"] == figures["bridge_udp_us"] / figures["pingpong_udp_us"]
    assert set(_children()) <= before


def test_codec_and_memory_figures_are_measured():
    figures = bench.codec_figures(200)
    assert set(figures) >= {"bridge_encode_sensor_us", "bridge_decode_actuator_us",
                            "pymavlink_parse_sensor_us"}  # fmt: skip
    assert all(v > 0 for v in figures.values())
    assert bench.memory_exchange_us(200) > 0


def test_the_spinning_ping_pong_is_measured_and_stops_its_peer():
    # GIVEN a short spinning UDP ping-pong  WHEN it returns
    before = set(_children())
    us = bench.pingpong_figures("udp", ticks=200, rounds=1, spin_s=300e-6)
    # THEN a positive round trip, and no peer process is left
    assert math.isfinite(us) and us > 0
    assert set(_children()) <= before

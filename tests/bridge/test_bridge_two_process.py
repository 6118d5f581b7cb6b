"""Lockstep between two processes, and the tlog of a killed process.

GIVEN this process as the simulator (strict lockstep) and ``python -m hil_bridge.peer
controller`` as the vehicle in another process
WHEN 10,000 ticks run over UDP, then over TCP
THEN the vehicle saw every tick exactly once, in order, evenly spaced, both ends end with
the same last time_usec, and no reply was stale or missing.
"""

from __future__ import annotations

import os
import signal

import pytest
from bridge_helpers import peer_process, peer_report, sensor
from pymavlink import mavutil

from hil_bridge import MavLink, SimulatorEnd, open_transport

TICKS = 10_000
DT_US = 1000


@pytest.mark.parametrize("server, client", [("udpin", "udpout"), ("tcpin", "tcp")])
def test_10000_tick_lockstep_between_two_processes(server, client, tmp_path):
    link = MavLink(open_transport(f"{server}:127.0.0.1:0"), 1, 200, tlog_path=tmp_path / "sim.tlog")
    port = link.transport.local_address[1]
    sim = SimulatorEnd(link, "strict", reply_timeout_s=5.0)
    try:
        with peer_process(
            "controller", "--url", f"{client}:127.0.0.1:{port}", "--ticks", str(TICKS),
            "--expect-step-us", str(DT_US),
        ) as peer:  # fmt: skip
            first = sim.boot(lambda k: (sensor(DT_US), ()), timeout_s=20.0)
            assert first.t_us == DT_US
            for k in range(1, TICKS):
                t = (k + 1) * DT_US
                sim.send_tick(sensor(t))
                assert sim.wait_reply().t_us == t
            report = peer_report(peer)
    finally:
        link.close()
    snap = link.counters.snapshot()
    assert report["answered"] == TICKS and report["gaps"] == 0
    assert report["first_t_us"] == DT_US and report["last_t_us"] == sim.t_us == TICKS * DT_US
    assert report["counters"]["stale_sensor"] == 0
    # boot re-sent tick 0 until the reply, and a tick whose reply was slow (a busy host) was
    # sent again: the re-sends that reached the vehicle were counted there as duplicates
    # (those sent before it dialled in were dropped here) and answered again
    delivered_boot = sim.boot_frames_sent - snap.send_failures
    repeated = report["counters"]["repeated_answers"]
    assert report["counters"]["duplicate_sensor"] == delivered_boot - 1 + snap.resent_ticks
    assert repeated <= report["counters"]["duplicate_sensor"]
    assert snap.replies == TICKS and snap.missing_replies == 0
    assert snap.stale_replies + snap.duplicate_replies == repeated
    assert snap.parse_errors == 0 and snap.latency_count == TICKS
    # the simulator's tlog holds every frame of the link, both directions
    log = mavutil.mavlink_connection(str(tmp_path / "sim.tlog"))
    types: dict[str, int] = {}
    while (m := log.recv_match()) is not None:
        types[m.get_type()] = types.get(m.get_type(), 0) + 1
    assert types.get("HIL_SENSOR") == snap.frames_out
    assert types.get("HIL_ACTUATOR_CONTROLS") == TICKS + repeated
    assert sum(types.values()) == snap.frames_in + snap.frames_out and "BAD_DATA" not in types


def test_tlog_of_a_sigkilled_process_is_readable_up_to_the_last_frame(tmp_path):
    # GIVEN a vehicle process writing a tlog (flushed every 16 frames = 8 ticks), killed
    # with SIGKILL while traffic flows
    path = tmp_path / "vehicle.tlog"
    link = MavLink(open_transport("udpin:127.0.0.1:0"), 1, 200)
    port = link.transport.local_address[1]
    sim = SimulatorEnd(link, "strict", reply_timeout_s=5.0)
    n = 3000
    try:
        with peer_process(
            "controller", "--url", f"udpout:127.0.0.1:{port}", "--tlog", str(path),
            "--tlog-flush-frames", "16",
        ) as peer:  # fmt: skip
            sim.boot(lambda k: (sensor(DT_US), ()), timeout_s=20.0)
            for k in range(1, n):
                sim.send_tick(sensor((k + 1) * DT_US))
                sim.wait_reply()
            sim.send_tick(sensor((n + 1) * DT_US))
            os.kill(peer.pid, signal.SIGKILL)
            peer.wait(timeout=5)
    finally:
        link.close()
    # WHEN pymavlink reads the file
    log = mavutil.mavlink_connection(str(path))
    sensors, replies = [], []
    while (m := log.recv_match()) is not None:
        assert m.get_type() != "BAD_DATA"
        if m.get_type() == "HIL_SENSOR":
            sensors.append(m.time_usec)
        elif m.get_type() == "HIL_ACTUATOR_CONTROLS":
            replies.append(m.time_usec)
    # THEN every record parses, the file ends on a record boundary, and at most the last
    # buffered 16 frames (8 ticks) are missing
    _frame_lengths(path)
    assert sensors == sorted(sensors) and replies == sorted(replies)
    distinct = sorted(set(replies))  # a tick sent again (slow host) is answered again
    assert len(distinct) >= n - 8 and distinct[-1] >= (n - 8) * DT_US
    assert distinct == [(k + 1) * DT_US for k in range(len(distinct))]


def _frame_lengths(path) -> list[int]:
    data = path.read_bytes()
    out, o = [], 0
    while o < len(data):
        n = data[o + 9] + 12 + (13 if data[o + 10] & 1 else 0)  # after the 8-byte stamp
        out.append(n)
        o += 8 + n
    assert o == len(data), "the file ends inside a record"
    return out

"""Floods during real-time flights (plant and vehicle as processes, the flood from a third):
strangers on the plant's HIL port cost the flight nothing."""

from __future__ import annotations

from realtime_rig import Flood, fly

from hil_bridge.codec import Encoder
from hil_bridge.records import ActuatorFrame

MISSION = """
[mission]
name = "flood"
duration_s = 3.0
seed = 3
mode = "realtime"
link = "udp"
rate_hz = 250  # PX4's SITL rate: real time that a loaded 2-core machine keeps

[[event]]
t_s = 1.0
action = "roll_pulses"
amplitude_deg = 10.0
width_s = 0.35
count = 2
gap_s = 0.5
"""

FLOOD_HZ = 100_000  # the target; a loaded 2-core host sends what it can (printed, see below)
MIN_FLOOD_HZ = 10_000  # below this the host is too busy for the flood to say anything


def _hil_flood_payloads() -> list[bytes]:
    """Garbage, a foreign system's HIL_ACTUATOR_CONTROLS (valid CRC, full thrust) and a
    heartbeat with a corrupted checksum."""
    from pymavlink.dialects.v20 import common as mavlink

    act = Encoder(2, 1).actuator(ActuatorFrame(10**9, (1.0,) * 16, 129, 1))
    beat = bytearray(Encoder(1, 1).encode(mavlink.MAVLink_heartbeat_message(2, 0, 0, 0, 4, 3)))
    beat[-1] ^= 0xFF
    return [b"\xfd" + bytes(range(60)), act, bytes(beat)]


def test_a_flood_of_strangers_on_the_plant_port_changes_nothing_in_a_real_time_flight(tmp_path):
    # GIVEN the same real-time flight twice at the same time (so both see the same host):
    # one quiet, one with a flood of up to 100,000 foreign datagrams a second on its plant's
    # HIL port for the whole flight (from another process at the flight's priority, in
    # sendmmsg batches: what this host can send)
    from concurrent.futures import ThreadPoolExecutor

    sent: list[tuple[int, float]] = []

    def flood(port, _vehicle):
        flood.proc = Flood(port, FLOOD_HZ, 4.0, _hil_flood_payloads())

    try:
        with ThreadPoolExecutor(2) as pool:
            flights = [pool.submit(fly, tmp_path, "quiet", MISSION),
                       pool.submit(fly, tmp_path, "loud", MISSION, during=flood)]
            quiet, loud = (f.result() for f in flights)
        sent.append(flood.proc.result())
    finally:
        if hasattr(flood, "proc"):
            flood.proc.kill()
    n, secs = sent[0]
    rate = n / secs
    print(
        f"flood: {n} datagrams in {secs:.2f} s = {rate:.0f}/s; rms error vs q_c "
        f"{quiet.rms_error_vs_cmd_deg():.3f} deg quiet, {loud.rms_error_vs_cmd_deg():.3f} deg "
        f"flooded; max {quiet.max_error_vs_cmd_deg():.2f} / {loud.max_error_vs_cmd_deg():.2f}"
    )
    # THEN both fly the whole mission, ok, and the tracking error (RMS against q_c) differs
    # by less than 0.5° (the max of one tick is the host's scheduling, flood or not)
    # (a vehicle that falls behind skips ticks to answer the newest: no row for those)
    for f in (quiet, loud):
        assert f.summary["verdict"]["status"] == "ok", f.plant
        assert f.summary["ticks"] == 750 and f.tel.n >= 0.9 * 750
    assert abs(loud.rms_error_vs_cmd_deg() - quiet.rms_error_vs_cmd_deg()) < 0.5
    # AND the kernel kept them away: the strangers were counted at the door (its socket and
    # the kernel's drops there), not served (the plant kept its one peer), and not one reached
    # the flight's socket: its link saw no garbage, no bad CRC, no foreign system
    counters = loud.summary["counters"]
    assert counters["peer_connects"] == 1 and counters["foreign_peer"] > 0.5 * n
    for name in ("crc_errors", "bytes_skipped", "truncated_frames", "foreign_sysid",
                 "unexpected_msgid"):
        assert counters[name] == 0, (name, counters[name])
    assert rate > MIN_FLOOD_HZ, f"the flood reached only {rate:.0f}/s on this machine"

"""Strict lockstep over a lossy UDP link: a lost datagram costs time, never the flight."""

from __future__ import annotations

from realtime_rig import LossyRelay, fly

MISSION = """
[mission]
name = "lossy"
duration_s = 2.0
seed = 4
mode = "lockstep"
link = "udp"

[[event]]
t_s = 0.4
action = "attitude"
roll_deg = 12.0
pitch_deg = -6.0
yaw_deg = 0.0

[[event]]
t_s = 1.2
action = "attitude"
roll_deg = 0.0
pitch_deg = 0.0
yaw_deg = 0.0
"""


def test_lockstep_through_a_relay_losing_duplicating_and_reordering_flies_the_same_flight(
    tmp_path,
):
    # GIVEN the same lockstep flight twice: straight, then through a relay that drops 5 %,
    # duplicates 1 % and reorders 1 % of the datagrams in each direction
    clean = fly(tmp_path, "clean", MISSION, mode="lockstep")
    relay = LossyRelay(drop=0.05, duplicate=0.01, reorder=0.01, seed=7)
    try:
        lossy = fly(tmp_path, "lossy", MISSION, mode="lockstep", relay=relay.start)
    finally:
        relay.stop()
    c = lossy.summary["counters"]
    print(
        f"relay: {relay.counts}; plant: resent_ticks {c['resent_ticks']}, duplicate_replies "
        f"{c['duplicate_replies']}, stale_replies {c['stale_replies']}, wall "
        f"{lossy.summary['wall_time_s']:.2f} s (clean {clean.summary['wall_time_s']:.2f} s)"
    )
    # THEN it completes, ok, and its telemetry.csv is byte-identical to the clean flight's
    assert lossy.summary["ended"] == "duration" and lossy.summary["verdict"]["status"] == "ok"
    assert relay.counts["dropped"] >= 100 and relay.counts["duplicated"] >= 10
    assert relay.counts["reordered"] >= 10
    assert (tmp_path / "lossy" / "telemetry.csv").read_bytes() == (
        tmp_path / "clean" / "telemetry.csv"
    ).read_bytes()
    # AND the losses were made good by re-sending ticks, answered with the reply already made
    assert c["resent_ticks"] >= relay.counts["dropped"] // 2

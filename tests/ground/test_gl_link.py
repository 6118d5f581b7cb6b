"""The link around the protocols: garbage, unknown messages, PING, configuration errors."""

from __future__ import annotations

import pytest
from ground_fakes import FakeVehicle
from ground_rig import acks, command_long
from pymavlink.dialects.v20 import common as mav

from controller.vehicle.ground_link import GroundLink


def test_garbage_is_counted_and_skipped(rig):
    # GIVEN a datagram of garbage and one with a corrupted CRC
    good = command_long(400, 1.0).pack(mav.MAVLink(None, srcSystem=245, srcComponent=190))
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    rig.gcs.send_raw(b"\xfd\x09 this is not mavlink at all \x00\x01")
    rig.gcs.send_raw(bytes(bad))
    rig.run(0.005)
    # WHEN a good command follows
    out = rig.exchange(command_long(400, 1.0))
    # THEN the bad frames were counted, nothing executed for them, the good one handled
    assert rig.gl.counters.bad_frames >= 2
    assert acks(out, 400) == [0] and rig.vehicle.count("arm") == 1


def test_an_unknown_message_type_is_counted(rig):
    # GIVEN a message the vehicle has no use for (MANUAL_CONTROL)
    rig.exchange(mav.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0))
    # THEN it is counted as unknown
    assert rig.gl.counters.unknown == 1


def test_ping_requests_are_answered_to_the_sender(rig):
    # GIVEN a PING request (target 0)
    out = rig.exchange(mav.MAVLink_ping_message(123456, 7, 0, 0))
    pong = rig.gcs.of_type("PING", out)
    # THEN the answer carries the same time and seq, addressed to the sender
    assert [(p.time_usec, p.seq, p.target_system, p.target_component) for p in pong] == [
        (123456, 7, 245, 190)
    ]


def test_the_ground_peer_is_counted_while_it_speaks(rig):
    # GIVEN a GCS heartbeat
    rig.exchange(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    during = rig.gl.counters.ground_peers
    # WHEN it stays silent for 6 s
    rig.run(6.0, dt_s=0.01)
    # THEN it counted as a peer, then no longer
    assert (during, rig.gl.counters.ground_peers) == (1, 0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"urls": ["http:127.0.0.1:5760"]}, "unknown scheme 'http'"),
        ({"urls": ["udpout:127.0.0.1:99999"]}, "port 99999"),
        ({"urls": "udpout:127.0.0.1:14540"}, "non-empty list"),
        ({"heartbeat_hz": 0.5}, "heartbeat_hz"),
        ({"stream_hz": {253: 5.0}}, "message id 253"),
        ({"stream_hz": {30: 5000.0}}, "faster than the 1 kHz"),
        ({"offboard_timeout_s": 0.0}, "offboard_timeout_s"),
        ({"system_id": 0}, "system_id"),
    ],
)
def test_bad_configuration_is_refused_naming_it(kwargs, match):
    # GIVEN a configuration mistake
    args = {"urls": ["udpout:127.0.0.1:14999"], **kwargs}
    urls = args.pop("urls")
    # THEN the constructor raises ValueError naming the option and value
    with pytest.raises(ValueError, match=match):
        GroundLink(urls, FakeVehicle(), **args).close()


def test_close_is_idempotent():
    # GIVEN an open ground link
    gl = GroundLink(["udpout:127.0.0.1:14999"], FakeVehicle())
    # WHEN closed twice
    gl.close()
    gl.close()
    # THEN nothing fails and the URL is still reported
    assert gl.urls == ["udpout:127.0.0.1:14999"]


def test_with_a_signing_key_unsigned_frames_are_dropped_and_signed_ones_served(rig_factory):
    # GIVEN a ground link with a MAVLink 2 signing key, and a GCS that knows it
    import os
    import time

    key = os.urandom(32)
    rig = rig_factory(signing_key=key)
    unsigned = rig.exchange(command_long(400, 1.0))
    sig = rig.gcs.mav.signing
    sig.secret_key, sig.sign_outgoing, sig.link_id = key, True, 0
    sig.timestamp = int((time.time() - 1420070400) * 100000)
    signed = rig.exchange(command_long(400, 1.0))
    raw = [m.get_msgbuf() for m in signed if m.get_type() == "COMMAND_ACK"]
    # THEN the unsigned arm is dropped and counted; the signed one is ACKed, signed
    assert acks(unsigned, 400) == [] and rig.gl.counters.signature_rejects == 1
    assert acks(signed, 400) == [0] and rig.vehicle.count("arm") == 1
    assert raw and raw[0][2] & 0x01  # incompat_flags: MAVLINK_IFLAG_SIGNED


@pytest.mark.parametrize("url, want", [
    ("udpin:127.0.0.1:14540", "udpin://127.0.0.1:14540"),
    ("udpin://127.0.0.1:14540", "udpin://127.0.0.1:14540"),
    ("udpout:127.0.0.1:14550", "udpout://127.0.0.1:14550"),
    ("udp:127.0.0.1:14540", "udpin://127.0.0.1:14540"),
    ("tcp:127.0.0.1:5760", "tcpout://127.0.0.1:5760"),
    ("tcpout://127.0.0.1:5760", "tcpout://127.0.0.1:5760"),
    ("/dev/ttyACM0,57600", "serial:///dev/ttyACM0:57600"),
    ("serial:///dev/ttyACM0:57600", "serial:///dev/ttyACM0:57600"),
])
def test_one_spelling_rule_pymavlinks_everywhere_mavsdks_accepted(url, want):
    # GIVEN a URL in pymavlink's or MAVSDK's spelling
    # THEN it parses, and MAVSDK is handed its own spelling of the same link
    from hil_bridge.transport import mavsdk_url, parse_url

    assert mavsdk_url(url) == want
    assert parse_url(url) == parse_url(want)


def test_a_waiting_hil_frame_cuts_a_turns_ground_work_short(rig):
    # GIVEN 20 refused COMMAND_LONGs queued by the GCS and a HIL frame said to be waiting
    from controller.vehicle.ground_link import MAX_READS_PER_SERVICE

    for k in range(20):
        rig.gcs.send(command_long(400, 2.0 + k))  # ARM_DISARM with param1 2.0+k: refused
    rig.gl.hil_waiting = lambda: True
    # WHEN the loop serves the ground link once
    rig.gl.service(rig.now_s + 1e-3)
    # THEN one command was handled, and the turn went back to the HIL link
    assert rig.gl.counters.commands == 1 and rig.gl.counters.hil_yields == 1
    # AND with no HIL frame waiting a turn reads its full share
    rig.gl.hil_waiting = lambda: False
    rig.gl.service(rig.now_s + 2e-3)
    assert rig.gl.counters.commands == 1 + MAX_READS_PER_SERVICE
    assert rig.gl.counters.hil_yields == 1

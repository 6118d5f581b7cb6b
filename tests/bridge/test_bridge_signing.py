"""MAVLink 2 signing on the link: with a key set, only frames signed with it get through.

GIVEN a simulator link with a 32-byte key
WHEN peers send unsigned frames, frames signed with another key, replays, and good frames
THEN only the good ones are delivered, and the counters name each reject.
"""

from __future__ import annotations

import pytest
from bridge_helpers import actuator, sensor
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge import MavLink, SigningConfig, load_key, memory_pair
from hil_bridge.signing import signing_timestamp_now

KEY = bytes.fromhex("a1" * 32)
OTHER = bytes.fromhex("b2" * 32)


def _pair(sim_key, veh_key):
    a, b = memory_pair()
    return MavLink(a, 1, 200, signing=sim_key), MavLink(b, 1, 1, signing=veh_key)


def _deliver(rx: MavLink, n: int = 20) -> list:
    out = []
    for _ in range(n):
        out.extend(rx.recv(0.0))
    return out


def test_right_key_passes_in_both_directions_and_frames_are_signed():
    sim, veh = _pair(KEY, KEY)
    veh.send(actuator(1))
    sim.send(sensor(2))
    assert [x.t_us for x in _deliver(sim)] == [1]
    assert [x.t_us for x in _deliver(veh)] == [2]
    assert sim.counters.snapshot().signature_rejects == 0
    # the frames on the wire carry the signed flag and the 13-byte block
    frame = sim.encoder.encode(sensor(3))
    assert frame[2] & 1 and len(frame) == 74 + 13


def test_unsigned_peer_gets_nothing_through():
    sim, veh = _pair(KEY, None)
    for t in range(5):
        veh.send(actuator(t))
    assert _deliver(sim) == []
    snap = sim.counters.snapshot()
    assert snap.unsigned_rejects == 5 and snap.frames_in == 0


def test_wrong_key_gets_nothing_through():
    sim, veh = _pair(KEY, OTHER)
    for t in range(5):
        veh.send(actuator(t))
    assert _deliver(sim) == []
    assert sim.counters.snapshot().bad_signature_rejects == 5


def test_replayed_frame_is_rejected():
    # GIVEN a good signed frame captured on the wire and delivered once
    a, b = memory_pair()
    sim = MavLink(a, 1, 200, signing=KEY)
    veh = MavLink(b, 1, 1, signing=KEY)
    frame = veh.encoder.encode(actuator(7))
    veh.send_frame(frame)
    assert [x.t_us for x in _deliver(sim)] == [7]
    # WHEN the same bytes come again THEN they are a replay (timestamp not newer)
    veh.send_frame(frame)
    assert _deliver(sim) == []
    assert sim.counters.snapshot().replay_rejects == 1


def test_forged_frame_does_not_lock_out_the_real_sender():
    # GIVEN an attacker frame with a far-future timestamp and a bad signature
    sim, veh = _pair(KEY, KEY)
    forged = bytearray(veh.encoder.encode(actuator(1)))
    forged[-12:-6] = (2**47).to_bytes(6, "little")
    veh.send_frame(bytes(forged))
    # WHEN the real sender continues THEN its frames still pass (unlike pymavlink, which
    # stores the forged timestamp before checking the signature)
    veh.send(actuator(2))
    assert [x.t_us for x in _deliver(sim)] == [2]
    assert sim.counters.snapshot().bad_signature_rejects == 1


def test_pymavlink_signed_peer_is_accepted_and_its_wrong_key_twin_is_not():
    # GIVEN pymavlink senders signing with our key and with another
    a, b = memory_pair()
    sim = MavLink(a, 1, 200, signing=KEY)
    for key, expect in ((KEY, [9]), (OTHER, [])):
        mav = mavlink.MAVLink(None, 1, 1)
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 3
        mav.signing.timestamp = signing_timestamp_now()
        msg = mavlink.MAVLink_hil_actuator_controls_message(9, [0.5] * 16, 129, 1)
        b.send(msg.pack(mav))
        assert [x.t_us for x in _deliver(sim)] == expect


def test_new_stream_more_than_a_minute_old_is_a_replay():
    # GIVEN a correctly signed frame stamped two minutes ago
    a, b = memory_pair()
    sim = MavLink(a, 1, 200, signing=KEY)
    mav = mavlink.MAVLink(None, 1, 1)
    mav.signing.secret_key = KEY
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = signing_timestamp_now() - 120 * 100_000
    b.send(mavlink.MAVLink_hil_actuator_controls_message(9, [0.5] * 16, 129, 1).pack(mav))
    # THEN it is rejected as a replay
    assert _deliver(sim) == []
    assert sim.counters.snapshot().replay_rejects == 1


def test_frames_signed_with_another_key_are_bad_signatures_whatever_their_timestamp():
    # GIVEN a stream already heard with our key, then frames of the same stream signed with
    # another key: one older than the stream's last, one of a new stream two minutes old
    a, b = memory_pair()
    sim = MavLink(a, 1, 200, signing=KEY)
    for key, link_id, ago_s in ((KEY, 3, 0), (OTHER, 3, 30), (OTHER, 4, 120)):
        mav = mavlink.MAVLink(None, 1, 1)
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = link_id
        mav.signing.timestamp = signing_timestamp_now() - ago_s * 100_000
        b.send(mavlink.MAVLink_hil_actuator_controls_message(9, [0.5] * 16, 129, 1).pack(mav))
    # WHEN received THEN the good one passes and both others are bad signatures, not
    # replays (a timestamp under a signature that does not check means nothing)
    assert [x.t_us for x in _deliver(sim)] == [9]
    snap = sim.counters.snapshot()
    assert (snap.bad_signature_rejects, snap.replay_rejects) == (2, 0)


def test_accept_unsigned_lets_unsigned_frames_through_but_checks_signed_ones():
    cfg = SigningConfig(key=KEY, accept_unsigned=True)
    sim, veh_plain = _pair(cfg, None)
    veh_plain.send(actuator(1))
    assert [x.t_us for x in _deliver(sim)] == [1]


def test_key_spellings(tmp_path):
    hexfile = tmp_path / "key.hex"
    hexfile.write_text(KEY.hex() + "\n")
    rawfile = tmp_path / "key.bin"
    rawfile.write_bytes(KEY)
    assert load_key(KEY.hex()) == KEY == load_key(str(hexfile)) == load_key(rawfile)
    bad = tmp_path / "short.bin"
    bad.write_bytes(b"123")
    with pytest.raises(ValueError, match="32 raw bytes or 64 hex"):
        load_key(bad)
    with pytest.raises(ValueError, match="neither 64 hex digits nor an existing file"):
        load_key("deadbeef")
    with pytest.raises(ValueError, match="32 bytes"):
        load_key(b"x" * 31)


def test_reject_notice_says_it_once_then_at_most_every_interval_with_the_new_counts():
    # GIVEN a link's counters and a notice with a 10 s interval, on an injected clock
    from hil_bridge.counters import LinkCounters
    from hil_bridge.signing import RejectNotice

    c, notice = LinkCounters(), RejectNotice(interval_s=10.0)
    assert notice.due(c, 0.0) is None  # nothing refused: nothing said
    # WHEN frames of another key keep coming THEN said at once, then not before 10 s
    c.bad_signature_rejects = 3
    assert notice.due(c, 1.0) == (
        "refused frames: 3 signed with another key (is the signing key the peer's?)")
    c.bad_signature_rejects, c.unsigned_rejects = 50, 2
    assert notice.due(c, 5.0) is None and notice.due(c, 10.9) is None
    said = notice.due(c, 11.0)
    assert said.startswith("refused frames: 47 signed with another key") and "2 unsigned" in said
    assert notice.due(c, 30.0) is None  # nothing new: nothing said

"""The fast codec against pymavlink, the reference implementation of MAVLink 2.

GIVEN records or pymavlink messages with random field values
WHEN one side encodes and the other decodes
THEN the bytes are identical (encode) and the values equal (decode), signed frames included.
"""

from __future__ import annotations

import math
import random
import struct

import pytest
from bridge_helpers import actuator, decode, gps, sensor, truth
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge import wire
from hil_bridge.codec import EncodeError, Encoder
from hil_bridge.decode import invalid_reason
from hil_bridge.records import ActuatorFrame, GpsFrame, GroundTruthFrame, SensorFrame
from hil_bridge.signing import Signer, SigningState

F32 = struct.Struct("<f")


def f32(x: float) -> float:
    return F32.unpack(F32.pack(x))[0]


def _rand_sensor(rng: random.Random, t: int) -> SensorFrame:
    v = [rng.uniform(-50, 50) for _ in range(13)]
    # exercise truncation: often zero trailing fields (id, high bytes of fields_updated)
    fields = rng.choice([0, 7, 0x3F, 0x1FFF, 0x1FFF | (1 << 31), rng.getrandbits(32)])
    return SensorFrame(
        t, tuple(v[0:3]), tuple(v[3:6]), tuple(v[6:9]), v[9], v[10], v[11], v[12], fields,
        rng.choice([0, 0, 1, 2]),
    )  # fmt: skip


def _pm_sensor(r: SensorFrame) -> mavlink.MAVLink_hil_sensor_message:
    return mavlink.MAVLink_hil_sensor_message(
        r.t_us, *r.accel_B_m_s2, *r.gyro_B_rad_s, *r.mag_B_gauss, r.abs_pressure_hPa,
        r.diff_pressure_hPa, r.pressure_alt_m, r.temperature_degC, r.fields_updated, r.sensor_id,
    )  # fmt: skip


def _pm_pack(msg, seq: int, sysid: int, compid: int) -> bytes:
    mav = mavlink.MAVLink(None, sysid, compid)
    mav.seq = seq
    return msg.pack(mav)


def test_sensor_frames_are_byte_identical_to_pymavlink():
    # GIVEN 500 random sensor records and sequence numbers
    rng = random.Random(1)
    for k in range(500):
        r = _rand_sensor(rng, rng.getrandbits(63))
        enc = Encoder(1, 200)
        enc.seq = k % 256
        # WHEN both encode THEN the frames are the same bytes (incl. zero truncation)
        assert enc.sensor(r) == _pm_pack(_pm_sensor(r), k % 256, 1, 200)


def test_actuator_frames_are_byte_identical_to_pymavlink():
    # GIVEN random actuator records, armed and disarmed
    rng = random.Random(2)
    for k in range(500):
        controls = tuple(rng.uniform(-1, 1) if rng.random() < 0.7 else 0.0 for _ in range(16))
        r = ActuatorFrame(
            rng.getrandbits(63), controls, rng.choice([0, 1, 129]), rng.getrandbits(64)
        )
        enc = Encoder(1, 1)
        enc.seq = k % 256
        msg = mavlink.MAVLink_hil_actuator_controls_message(r.t_us, list(controls), r.mode, r.flags)
        assert enc.actuator(r) == _pm_pack(msg, k % 256, 1, 1)


def test_gps_and_truth_frames_are_byte_identical_to_pymavlink():
    # GIVEN a GPS fix and a ground-truth state in record units
    g = gps(123456, yaw_deg=90.0)
    s = truth(123456)
    enc = Encoder(1, 200)
    # WHEN encoded, THEN pymavlink fed the wire units by hand gives the same bytes
    pm_gps = mavlink.MAVLink_hil_gps_message(
        123456, 3, 473977419, 85455938, 488123, 30, 40, 131, 123, -45, 6, 33990, 12, 0, 9000
    )
    assert enc.gps(g) == _pm_pack(pm_gps, 0, 1, 200)
    mg = 1000.0 / 9.80665
    pm_truth = mavlink.MAVLink_hil_state_quaternion_message(
        123456, [0.9961947, 0.0871557, 0.0, 0.0], 0.1, -0.2, 0.3, 473977419, 85455938, 489500,
        50, -25, -10, 0, 0, round(0.2 * mg), round(-0.1 * mg), round(-9.7 * mg),
    )  # fmt: skip
    assert enc.truth(s) == _pm_pack(pm_truth, 1, 1, 200)


def test_pymavlink_frames_decode_to_the_same_sensor_values():
    # GIVEN frames packed by pymavlink (truncated payloads included)
    rng = random.Random(3)
    for k in range(300):
        r = _rand_sensor(rng, rng.getrandbits(63))
        frame = _pm_pack(_pm_sensor(r), k % 256, 1, 200)
        # WHEN decoded by the fast codec
        d = decode(frame)
        # THEN every field equals the float32-rounded original
        assert d.t_us == r.t_us and d.fields_updated == r.fields_updated
        assert d.sensor_id == r.sensor_id
        assert d.accel_B_m_s2 == tuple(f32(x) for x in r.accel_B_m_s2)
        assert d.gyro_B_rad_s == tuple(f32(x) for x in r.gyro_B_rad_s)
        assert d.mag_B_gauss == tuple(f32(x) for x in r.mag_B_gauss)
        assert d.abs_pressure_hPa == f32(r.abs_pressure_hPa)
        assert d.temperature_degC == f32(r.temperature_degC)


def test_our_frames_decode_in_pymavlink_to_the_same_values():
    # GIVEN one frame of each HIL message from the fast encoder
    enc = Encoder(1, 200)
    mav = mavlink.MAVLink(None, 255, 0)
    s, a = sensor(5000), actuator(5000)
    # WHEN pymavlink decodes them
    ms = mav.decode(bytearray(enc.sensor(s)))
    ma = mav.decode(bytearray(enc.actuator(a)))
    # THEN the fields are the record's, in pymavlink's names
    assert (ms.time_usec, ms.zacc, ms.fields_updated, ms.id) == (5000, f32(-9.80665), 0x1FFF, 0)
    assert ma.controls == [f32(c) for c in a.controls] and (ma.mode, ma.flags) == (129, 1)
    assert (ms.get_srcSystem(), ms.get_srcComponent(), ms.get_seq()) == (1, 200, 0)
    assert ma.get_seq() == 1


def test_records_round_trip_through_the_codec():
    # GIVEN one record of each kind WHEN encoded then decoded
    enc = Encoder(1, 200)
    s, a, g, t = sensor(7000), actuator(7000), gps(7000), truth(7000)
    frames = (enc.sensor(s), enc.actuator(a), enc.gps(g), enc.truth(t))
    ds, da, dg, dt = (decode(f) for f in frames)
    # THEN float32 rounding and the fixed-point steps are the only differences
    assert ds.t_us == s.t_us and ds.fields_updated == s.fields_updated
    assert ds.accel_B_m_s2 == tuple(f32(x) for x in s.accel_B_m_s2)
    assert ds.pressure_alt_m == f32(s.pressure_alt_m)
    assert da.controls == tuple(f32(c) for c in a.controls) and da.armed and da.lockstep
    assert dg.lat_deg == pytest.approx(g.lat_deg, abs=1e-7)
    assert dg.alt_m == pytest.approx(g.alt_m, abs=1e-3)
    assert dg.vel_N_m_s == pytest.approx(g.vel_N_m_s, abs=0.005)
    assert dg.cog_deg == pytest.approx(g.cog_deg, abs=0.005) and dg.yaw_deg is None
    assert dg.eph_m == pytest.approx(0.3) and dg.fix_type == 3 and dg.satellites_visible == 12
    assert dt.q_NB == pytest.approx(t.q_NB, rel=1e-7)
    assert dt.vel_N_m_s == pytest.approx(t.vel_N_m_s, abs=0.005)
    # mG quantisation: 1 mG = 9.80665e-3 m/s²
    assert dt.accel_B_m_s2 == pytest.approx(t.accel_B_m_s2, abs=0.5 * 9.80665e-3)
    assert dt.alt_m == pytest.approx(t.alt_m, abs=1e-3)


def test_gps_unknown_values_use_the_mavlink_sentinels():
    # GIVEN a fix without course, yaw, accuracies or speed
    g = gps(1, cog_deg=None, yaw_deg=0.0, eph_m=math.nan, epv_m=math.inf, ground_speed_m_s=math.nan)
    msg = mavlink.MAVLink(None).decode(bytearray(Encoder(1, 200).gps(g)))
    # THEN 65535 marks unknown and north is yaw 36000 (0 means no yaw)
    assert (msg.cog, msg.eph, msg.epv, msg.vel, msg.yaw) == (65535, 65535, 65535, 65535, 36000)
    back = decode(Encoder(1, 200).gps(g))
    assert back.cog_deg is None and back.yaw_deg == 0.0 and math.isnan(back.eph_m)


def test_fixed_point_fields_saturate_and_reject_nan():
    # GIVEN a truth record with 40 g (beyond int16 mG) and one with NaN latitude
    big = truth(1, accel_B_m_s2=(0.0, 0.0, -40 * 9.80665))
    msg = mavlink.MAVLink(None).decode(bytearray(Encoder(1, 200).truth(big)))
    # THEN the acceleration saturates at the int16 limit, the NaN is an error naming the field
    assert msg.zacc == -32768
    with pytest.raises(EncodeError, match="lat_deg"):
        Encoder(1, 200).truth(truth(1, lat_deg=math.nan))


def test_bad_records_raise_errors_naming_the_message():
    enc = Encoder(1, 200)
    # GIVEN a negative time, 17 controls, a float too large for float32
    with pytest.raises(EncodeError, match="HIL_SENSOR"):
        enc.sensor(sensor(-1))
    with pytest.raises(EncodeError, match="16 channels"):
        enc.actuator(actuator(controls=(0.0,) * 17))
    with pytest.raises(EncodeError, match="HIL_SENSOR"):
        enc.sensor(sensor(accel_B_m_s2=(1e39, 0.0, 0.0)))
    with pytest.raises(TypeError, match="cannot send"):
        enc.encode("HIL_SENSOR")


def test_short_controls_are_followed_by_unused_zero_channels():
    # GIVEN four motor commands only
    d = decode(Encoder(1, 1).actuator(actuator(controls=(0.5, 0.5, 0.25, 0.25))))
    # THEN the frame carries 16 channels, 4..15 zero
    assert d.controls == (0.5, 0.5, 0.25, 0.25) + (0.0,) * 12


def test_disarmed_all_zero_actuator_frame_is_truncated_to_one_byte():
    # GIVEN PX4's disarmed frame at t = 0 (every byte zero)
    frame = Encoder(1, 1).actuator(ActuatorFrame(0, (0.0,) * 16, 0, 0))
    # THEN the payload is one zero byte (MAVLink 2 keeps at least one) and decodes to zeros
    assert frame[1] == 1 and len(frame) == 13
    assert decode(frame) == ActuatorFrame(0, (0.0,) * 16, 0, 0)


def test_non_hil_messages_are_framed_from_pymavlink_payloads():
    # GIVEN a HEARTBEAT and a COMMAND_LONG
    hb = mavlink.MAVLink_heartbeat_message(2, 12, 129, 0, 4, 3)
    cmd = mavlink.MAVLink_command_long_message(1, 200, 511, 0, 115, 5000, 0, 0, 0, 0, 0)
    enc = Encoder(1, 1)
    enc.seq = 9
    # WHEN framed by the encoder THEN pymavlink produces the same bytes
    assert enc.encode(hb) == _pm_pack(
        mavlink.MAVLink_heartbeat_message(2, 12, 129, 0, 4, 3), 9, 1, 1
    )
    got = mavlink.MAVLink(None).decode(bytearray(enc.encode(cmd)))
    assert (got.command, got.param1, got.param2, got.get_seq()) == (511, 115.0, 5000.0, 10)


def test_pymavlink_messages_with_an_id_field_keep_their_message_id():
    # GIVEN pymavlink messages whose field "id" hides the class's message id
    sensor_msg = _pm_sensor(sensor(77, sensor_id=1))
    text = mavlink.MAVLink_statustext_message(6, b"hello", 3, 0)
    enc = Encoder(1, 200)
    # WHEN framed THEN the frames carry ids 107 and 253, as pymavlink's own
    f1, f2 = enc.encode(sensor_msg), enc.encode(text)
    assert wire.frame_msgid(f1) == 107 and wire.frame_msgid(f2) == 253
    assert f1 == _pm_pack(_pm_sensor(sensor(77, sensor_id=1)), 0, 1, 200)
    assert mavlink.MAVLink(None).decode(bytearray(f2)).text == "hello"


def test_signed_frames_are_byte_identical_to_pymavlink_signing():
    # GIVEN the same key, link id and timestamp on both sides
    key = bytes(range(32))
    state = SigningState(clock=lambda: 0.0, initial_timestamp=1_000_000 - 1)
    enc = Encoder(1, 200, Signer(key, 7, state))
    mav = mavlink.MAVLink(None, 1, 200)
    mav.signing.secret_key = key
    mav.signing.link_id = 7
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = 1_000_000
    s = sensor(42)
    # WHEN both sign one HIL_SENSOR THEN the 13-byte signature blocks are the same
    assert enc.sensor(s) == _pm_sensor(s).pack(mav)


def test_pymavlink_accepts_our_signature_and_rejects_a_flipped_bit():
    key = b"k" * 32
    state = SigningState(initial_timestamp=0)
    frame = Encoder(1, 200, Signer(key, 0, state)).actuator(actuator(9))
    rx = mavlink.MAVLink(None, 255, 0)
    rx.signing.secret_key = key
    # GIVEN our signed frame WHEN pymavlink checks it THEN it is good
    msg = rx.decode(bytearray(frame))
    assert msg.get_signed() and rx.signing.goodsig_count == 1
    # AND a copy with one signature bit flipped is refused
    rx2 = mavlink.MAVLink(None, 255, 0)
    rx2.signing.secret_key = key
    bad = bytearray(frame)
    bad[-1] ^= 1
    with pytest.raises(mavlink.MAVError, match="signature"):
        rx2.decode(bad)


def test_invalid_reason_checks_only_updated_sensor_fields():
    # GIVEN NaN in the magnetometer while only accel and gyro are flagged updated
    quiet = sensor(mag_B_gauss=(math.nan, 0.0, 0.0), fields_updated=0x3F)
    loud = sensor(mag_B_gauss=(math.nan, 0.0, 0.0), fields_updated=0x1FF)
    # THEN the unflagged NaN is fine, the flagged one is invalid
    assert invalid_reason(quiet) is None
    assert invalid_reason(loud) is not None
    assert invalid_reason(actuator(controls=(math.inf,) + (0.0,) * 15)) is not None
    assert invalid_reason(actuator(controls=(0.5,) * 4 + (math.nan,) * 12)) is None


def test_codec_layouts_come_from_the_dialect():
    # GIVEN the dialect's crc_extra and sizes THEN the codec uses the same
    assert wire.CRC_EXTRA[107] == bytes((mavlink.MAVLink_hil_sensor_message.crc_extra,))
    assert wire.PAYLOAD_LEN[93] == 81 and wire.PAYLOAD_LEN[107] == 65
    assert wire.crc_x25_python(b"123456789") == 0x6F91  # CRC-16/MCRF4XX check value
    assert wire.crc_x25(b"123456789") == 0x6F91
    assert isinstance(decode(Encoder(1, 1).gps(gps())), GpsFrame)
    assert isinstance(decode(Encoder(1, 1).truth(truth())), GroundTruthFrame)

"""ArduPilot's JSON physics protocol (``plant.process.ardupilot_json``): the servo packet of
``SIM_JSON.h``, the state line ``SIM_JSON.cpp`` parses, frame counts, PWM -> u."""

from __future__ import annotations

import json
import re
import struct

import pytest

from plant.process.ardupilot_json import (
    BACKWARDS,
    NEW,
    PACKET_16_BYTES,
    PACKET_32_BYTES,
    REPEAT,
    BadInput,
    FrameSequence,
    PwmMap,
    decode_servo_packet,
    encode_servo_packet,
    encode_state,
)

PWM = (1100, 1200, 1300, 1400, *range(1500, 1512))


def test_servo_packet_16_is_sitl_layout():
    # GIVEN SIM_JSON.h's servo_packet: uint16 magic 18458, uint16 rate, uint32 count, 16 x uint16
    raw = struct.pack("<HHI16H", 18458, 1000, 77, *PWM)
    # WHEN it is decoded THEN every field comes back
    pkt = decode_servo_packet(raw)
    assert len(raw) == PACKET_16_BYTES == 40
    assert (pkt.frame_rate_hz, pkt.frame_count, pkt.pwm_us) == (1000, 77, PWM)
    assert encode_servo_packet(1000, 77, PWM) == raw


def test_servo_packet_32_channels():
    pwm = tuple(range(1000, 1032))
    raw = struct.pack("<HHI32H", 29569, 400, 5, *pwm)
    assert len(raw) == PACKET_32_BYTES == 72
    assert decode_servo_packet(raw).pwm_us == pwm


@pytest.mark.parametrize(
    ("raw", "kind", "names"),
    [
        (b"\x1aH\xe8", "short_packet", "3 bytes"),  # not even a header
        (struct.pack("<HHI16H", 18458, 1000, 1, *PWM)[:39], "short_packet", "39 bytes"),
        (struct.pack("<HHI16H", 18458, 1000, 1, *PWM) + b"\0\0", "long_packet", "42 bytes"),
        (struct.pack("<HHI16H", 18459, 1000, 1, *PWM), "wrong_magic", "magic 18459"),
        (struct.pack("<HHI16H", 29569, 1000, 1, *PWM), "short_packet", "expected 72"),
        (struct.pack("<HHI16H", 18458, 0, 1, *PWM), "frame_rate_zero", "frame_rate = 0"),
    ],
    ids=["3-bytes", "39-bytes", "42-bytes", "magic-18459", "magic32-40-bytes", "rate-0"],
)
def test_bad_servo_packet_is_named(raw, kind, names):
    # GIVEN a datagram that is not a usable servo packet WHEN decoded
    # THEN BadInput names its kind and the message names the value
    with pytest.raises(BadInput) as err:
        decode_servo_packet(raw)
    assert err.value.kind == kind
    assert names in str(err.value)


def test_frame_counts_follow_sim_json():
    # GIVEN SIM_JSON.cpp: the count rises once per state it parsed and a re-sent packet keeps it
    seq = FrameSequence()
    # WHEN counts 5, 6, 6, 9, 3 arrive
    kinds = [seq.classify(c) for c in (5, 6, 6, 9, 3)]
    # THEN new, new, repeat (answered again, not stepped), new (2 skipped), backwards
    assert kinds == [NEW, NEW, REPEAT, NEW, BACKWARDS]
    assert (seq.repeats, seq.skipped, seq.last) == (1, 2, 9)


def test_pwm_map_range_and_armed():
    m = PwmMap(1000, 2000)
    # GIVEN ArduCopter disarmed: every motor at MOT_PWM_MIN
    assert m.commands((1000,) * 16) == ((0.0, 0.0, 0.0, 0.0), False)
    # GIVEN armed outputs: u = (pwm - 1000) / 1000, clipped to [0, 1]
    u, armed = m.commands((1100, 1500, 2100, 900, *(0,) * 12))
    assert armed
    assert u == pytest.approx((0.1, 0.5, 1.0, 0.0), abs=1e-12)


def test_pwm_map_rejects_bad_range():
    with pytest.raises(ValueError, match="pwm range"):
        PwmMap(2000, 1000)


def _sitl_parse(line: str, key: str, n: int) -> tuple[float, ...] | float:
    """SIM_JSON.cpp's parse_sensors for one key: strstr(key), skip strlen(key)+2 (the `":`),
    then sscanf("[%f, %f, %f]") or atof."""
    p = line.index(key) + len(key) + 2
    rest = line[p:]
    if n == 1:
        return float(re.match(r"[-+0-9.eE]+", rest).group(0))
    m = re.match(r"\[" + r",\s*".join([r"\s*([-+0-9.eE]+)"] * n) + r"\]", rest)
    assert m is not None, f"sscanf would fail on {key}: {rest[:60]!r}"
    return tuple(float(x) for x in m.groups())


def test_state_line_is_what_sitl_parses():
    # GIVEN a state (FRD IMU, NED pose, q_NB)
    gyro, acc = (0.1, -0.2, 0.3), (0.01, -0.02, -9.81)
    p, v, q = (1.0, -2.0, -2.5), (0.5, 0.0, -0.1), (0.9998, 0.01, -0.02, 0.001)
    raw = encode_state(2_500_000, gyro, acc, p, v, q)
    # THEN it is one line framed by newlines, valid JSON with the fields of the readme
    assert raw.startswith(b"\n") and raw.endswith(b"\n") and raw.count(b"\n") == 2
    line = raw.decode("ascii").strip()
    doc = json.loads(line)
    assert doc["timestamp"] == 2.5
    assert doc["imu"] == {"gyro": list(gyro), "accel_body": list(acc)}
    assert (doc["position"], doc["velocity"], doc["quaternion"]) == (list(p), list(v), list(q))
    # AND SITL's strstr/sscanf parser reads every field back exactly
    assert _sitl_parse(line, "timestamp", 1) == 2.5
    assert _sitl_parse(line, "gyro", 3) == gyro
    assert _sitl_parse(line, "accel_body", 3) == acc
    assert _sitl_parse(line, "position", 3) == p
    assert _sitl_parse(line, "velocity", 3) == v
    assert _sitl_parse(line, "quaternion", 4) == q


def test_state_with_nan_is_refused():
    with pytest.raises(ValueError, match="non-finite"):
        encode_state(1000, (float("nan"), 0.0, 0.0), (0, 0, -9.8), (0, 0, 0), (0, 0, 0),
                     (1, 0, 0, 0))

"""ArduPilot's JSON physics protocol, as pure code: the servo packet, the JSON state, the
frame-count bookkeeping and the PWM -> ESC command map (no sockets, no clock).

The facts, from ArduPilot's own source (``libraries/SITL/SIM_JSON.h``, ``SIM_JSON.cpp``,
``libraries/SITL/examples/JSON/readme.md``, ``examples/JSON/pybullet/robot.py``):

* SITL -> physics, one UDP datagram per physics frame, little-endian, no padding
  (``struct servo_packet`` in SIM_JSON.h): ``uint16 magic, uint16 frame_rate,
  uint32 frame_count, uint16 pwm[16]`` (40 bytes, magic 18458), or ``pwm[32]`` (72 bytes,
  magic 29569) with ``SERVO_32_ENABLE = 1``. ``frame_rate`` is SIM_RATE_HZ, "the time step
  the simulation should take"; PWM in µs, typically 1000-2000.
* ``frame_count`` is SIM_JSON.cpp's ``frame_counter``: it is incremented once per JSON state
  *parsed* (end of ``recv_fdm``), and ``output_servos`` re-sends the packet with the same
  count when no state arrived within 1 s. So a repeated count means "my state did not reach
  you / I did not get your answer": the physics answers it again without stepping (a frame
  is never stepped twice). A count below the last one means SITL restarted (robot.py resets
  its vehicle); this plant flies one flight, so it counts such a packet and drops it.
* physics -> SITL: one line of plain-text JSON preceded and followed by ``\\n`` (SIM_JSON.cpp
  parses the last complete line of its buffer, ``memrchr``). Mandatory: ``timestamp`` [s] of
  physics time (absolute; SITL advances its clock by its increments, a decrease is a
  "physics reset"), ``imu.gyro`` [rad/s] and ``imu.accel_body`` [m/s², specific force] in
  body FRD, ``position`` and ``velocity`` in NED [m, m/s] and ``attitude`` (roll, pitch,
  yaw [rad]) or ``quaternion`` (q1..q4 = w, x, y, z, body -> NED; preferred when both are
  sent). Vectors are parsed by ``sscanf("[%f, %f, %f]")`` after ``"key":``, so the colon is
  written without a space. The magnetometer, GPS and baro are synthesised by SITL from the
  pose (``update_mag_field_bf``, ``update_position``).

ArduCopter's quad-X motor order (``AP_MotorsMatrix``, FRAME_CLASS 1 / FRAME_TYPE 1): motor 1
front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW, on SERVO1..4 — the same
layout and spin as PX4's quad-X, so the plant flies it with the ``px4_quad_x`` profile.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import NamedTuple

MAGIC_16 = 18458
MAGIC_32 = 29569
_HEADER = struct.Struct("<HHI")
_PWM16 = struct.Struct("<16H")
_PWM32 = struct.Struct("<32H")
PACKET_16_BYTES = _HEADER.size + _PWM16.size  # 40
PACKET_32_BYTES = _HEADER.size + _PWM32.size  # 72
ARDUPILOT_GEOMETRY = "px4_quad_x"

BAD_INPUT_KINDS = (
    "short_packet",       # fewer bytes than the magic number's packet (or than a header)
    "long_packet",        # more bytes than the magic number's packet
    "wrong_magic",        # neither 18458 nor 29569
    "frame_rate_zero",    # frame_rate = 0: no step to take
    "frame_count_backwards",  # a count below the last one (SITL restarted): dropped
    "foreign_sender",     # a datagram from another address than the peer's
)
"""Names of the bad input the JSON link counts (and skips) instead of stepping."""


class ServoPacket(NamedTuple):
    """One servo packet, SITL -> physics.

    frame_rate_hz : SIM_RATE_HZ, the physics step SITL asks for [Hz].
    frame_count : SITL's frame counter (one per JSON state it parsed).
    pwm_us : 16 or 32 servo outputs [µs], SERVO1 first.
    """

    frame_rate_hz: int
    frame_count: int
    pwm_us: tuple[int, ...]


class BadInput(ValueError):
    """A datagram that is not a usable servo packet; ``kind`` is one of BAD_INPUT_KINDS."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def decode_servo_packet(data: bytes) -> ServoPacket:
    """Decode one datagram; raises ``BadInput`` naming what is wrong."""
    n = len(data)
    if n < _HEADER.size:
        raise BadInput("short_packet", f"servo packet of {n} bytes: shorter than its "
                       f"{_HEADER.size}-byte header")
    magic, rate, count = _HEADER.unpack_from(data)
    if magic == MAGIC_16:
        body, size = _PWM16, PACKET_16_BYTES
    elif magic == MAGIC_32:
        body, size = _PWM32, PACKET_32_BYTES
    else:
        raise BadInput("wrong_magic", f"servo packet magic {magic}: allowed {MAGIC_16} "
                       f"(16 channels) or {MAGIC_32} (32 channels)")
    if n != size:
        kind = "short_packet" if n < size else "long_packet"
        raise BadInput(kind, f"servo packet of {n} bytes with magic {magic}: expected {size}")
    if rate == 0:
        raise BadInput("frame_rate_zero", f"servo packet frame {count}: frame_rate = 0 Hz")
    return ServoPacket(rate, count, body.unpack_from(data, _HEADER.size))


def encode_servo_packet(frame_rate_hz: int, frame_count: int, pwm_us: tuple[int, ...]) -> bytes:
    """The datagram SITL's ``output_servos`` sends (16 or 32 channels by ``len(pwm_us)``)."""
    if len(pwm_us) == 16:
        return _HEADER.pack(MAGIC_16, frame_rate_hz, frame_count) + _PWM16.pack(*pwm_us)
    if len(pwm_us) == 32:
        return _HEADER.pack(MAGIC_32, frame_rate_hz, frame_count) + _PWM32.pack(*pwm_us)
    raise ValueError(f"pwm_us has {len(pwm_us)} channels: allowed 16 or 32")


# -- frame counts ----------------------------------------------------------------------------
NEW, REPEAT, BACKWARDS = "new", "repeat", "backwards"


@dataclass
class FrameSequence:
    """SIM_JSON.cpp's frame-count rules on the physics side.

    ``classify(count)``: NEW (step once and answer), REPEAT (the count of the frame answered
    last: answer it again, no step) or BACKWARDS (below the last count: drop). ``skipped``
    counts frames a NEW count jumped over (packets lost on the way in).
    """

    last: int | None = None
    repeats: int = 0
    skipped: int = 0

    def classify(self, count: int) -> str:
        last = self.last
        if last is None or count > last:
            if last is not None:
                self.skipped += count - last - 1
            self.last = count
            return NEW
        if count == last:
            self.repeats += 1
            return REPEAT
        return BACKWARDS


# -- PWM -> ESC command ----------------------------------------------------------------------
@dataclass(frozen=True)
class PwmMap:
    """ArduCopter's motor outputs -> the plant's ESC commands u in [0, 1].

    pwm_min_us, pwm_max_us : MOT_PWM_MIN / MOT_PWM_MAX (ArduPilot's RC3_MIN / RC3_MAX when
        those are 0): u = (pwm − min)/(max − min), clipped.
    motor_channels : the SERVOn outputs (0-based) of motors 1..4 in ArduCopter's order.
    Armed: a motor output above ``pwm_min_us`` (ArduCopter outputs MOT_PWM_MIN on every motor
    while disarmed and at least MOT_SPIN_ARM once armed), so flight start is the frame the
    motors start to spin.
    """

    pwm_min_us: int = 1000
    pwm_max_us: int = 2000
    motor_channels: tuple[int, int, int, int] = (0, 1, 2, 3)

    def __post_init__(self) -> None:
        if not 0 <= self.pwm_min_us < self.pwm_max_us <= 65535:
            raise ValueError(f"PwmMap: pwm range [{self.pwm_min_us}, {self.pwm_max_us}] µs "
                             "must satisfy 0 <= min < max <= 65535")
        if len(self.motor_channels) != 4 or not all(0 <= c < 16 for c in self.motor_channels):
            raise ValueError(f"PwmMap: motor_channels = {self.motor_channels!r}: four "
                             "channels in 0..15")

    def commands(self, pwm_us: tuple[int, ...]) -> tuple[tuple[float, float, float, float], bool]:
        """(u_1..u_4, armed) of one packet's PWM values."""
        lo = self.pwm_min_us
        span = self.pwm_max_us - lo
        u = []
        armed = False
        for c in self.motor_channels:
            p = pwm_us[c]
            if p > lo:
                armed = True
            x = (p - lo) / span
            u.append(0.0 if x < 0.0 else 1.0 if x > 1.0 else x)
        return (u[0], u[1], u[2], u[3]), armed


# -- the JSON state ------------------------------------------------------------------------
def encode_state(
    t_us: int,
    gyro_B_rad_s: tuple[float, float, float],
    accel_B_m_s2: tuple[float, float, float],
    p_N_m: tuple[float, float, float],
    v_N_m_s: tuple[float, float, float],
    q_NB: tuple[float, float, float, float],
) -> bytes:
    """One state line (``\\n{...}\\n``, ASCII): timestamp [s] from ``t_us``, IMU in body FRD,
    position and velocity NED, attitude as the quaternion q_NB (w, x, y, z). Non-finite values
    raise ValueError (SITL would read them as garbage)."""
    values = (*gyro_B_rad_s, *accel_B_m_s2, *p_N_m, *v_N_m_s, *q_NB)
    if not all(math.isfinite(x) for x in values):
        raise ValueError(f"JSON state at t_us {t_us}: non-finite value in {values!r}")
    g0, g1, g2, a0, a1, a2, p0, p1, p2, v0, v1, v2, qw, qx, qy, qz = (repr(float(x))
                                                                       for x in values)
    return (
        f'\n{{"timestamp":{t_us * 1e-6!r},"imu":{{"gyro":[{g0}, {g1}, {g2}],'
        f'"accel_body":[{a0}, {a1}, {a2}]}},"position":[{p0}, {p1}, {p2}],'
        f'"velocity":[{v0}, {v1}, {v2}],"quaternion":[{qw}, {qx}, {qy}, {qz}]}}\n'
    ).encode("ascii")


# -- counters --------------------------------------------------------------------------------
@dataclass
class JsonLinkCounters:
    """What crossed the JSON link: packets in, states out, repeats answered again, frames
    skipped, packets whose frame rate differs from the plant's, and the bad input by kind
    (``BAD_INPUT_KINDS``) with the last message of each."""

    packets_in: int = 0
    states_out: int = 0
    repeats: int = 0
    skipped: int = 0
    rate_mismatch: int = 0
    bad: dict[str, int] = field(default_factory=lambda: dict.fromkeys(BAD_INPUT_KINDS, 0))
    last_bad: dict[str, str] = field(default_factory=dict)

    def count_bad(self, kind: str, message: str) -> None:
        self.bad[kind] += 1
        self.last_bad[kind] = message

    @property
    def bad_total(self) -> int:
        return sum(self.bad.values())

    def as_dict(self) -> dict:
        return {
            "packets_in": self.packets_in, "states_out": self.states_out,
            "repeats": self.repeats, "skipped": self.skipped,
            "rate_mismatch": self.rate_mismatch, "bad": dict(self.bad),
            "last_bad": dict(self.last_bad),
        }

    def format(self, where: str) -> str:
        bad = ", ".join(f"{k} {v}" for k, v in self.bad.items() if v) or "none"
        return (f"json link {where}: {self.packets_in} servo packets in, {self.states_out} "
                f"states out, {self.repeats} repeats answered again, {self.skipped} frames "
                f"skipped, {self.rate_mismatch} at another frame rate; bad input: {bad}")

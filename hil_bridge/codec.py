"""MAVLink 2 encoding of the four HIL messages, bit-exact with pymavlink, without its overhead.

``Encoder`` packs the payload of ``HIL_SENSOR`` (107), ``HIL_ACTUATOR_CONTROLS`` (93),
``HIL_GPS`` (113) and ``HIL_STATE_QUATERNION`` (115) with one precompiled ``struct.Struct``
each (``hil_bridge.payloads``) and frames it as MAVLink 2 (layout and checksum:
``hil_bridge.wire``); every other message of the common dialect is framed from pymavlink's
own payload packer. The link's decoders are ``hil_bridge.decode``.

* The payload's trailing zero bytes are cut on send (keeping at least one byte), as the
  MAVLink 2 spec and pymavlink do.

Record <-> wire units: HIL_SENSOR is SI (gauss, hPa) as in the records; HIL_GPS carries degE7,
mm, cm and cm/s, cdeg; HIL_STATE_QUATERNION carries degE7, mm, cm/s and mG. Encoding then
decoding gives back the record up to float32 rounding and that quantisation. Fixed-point
fields saturate at their range (a crash can exceed 32 g); a non-finite value in a
fixed-point field is an error (``ValueError`` naming the field).

Pure module: no I/O, no clock. Signing is injected (``hil_bridge.signing.Signer``).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.payloads import ACTUATOR as _ACTUATOR
from hil_bridge.payloads import GPS as _GPS
from hil_bridge.payloads import (
    MSG_ID_HIL_ACTUATOR_CONTROLS,
    MSG_ID_HIL_GPS,
    MSG_ID_HIL_SENSOR,
    MSG_ID_HIL_STATE_QUATERNION,
    STANDARD_GRAVITY_M_S2,
)
from hil_bridge.payloads import SENSOR as _SENSOR
from hil_bridge.payloads import TRUTH as _TRUTH
from hil_bridge.records import N_CONTROLS, ActuatorFrame, GpsFrame, GroundTruthFrame, SensorFrame
from hil_bridge.wire import CRC_EXTRA, HEADER_LEN, IFLAG_SIGNED, crc_x25

_HDR = struct.Struct("<BBBBBBHB")  # header after the magic byte
_CRC = struct.Struct("<H")
_X_SENSOR = CRC_EXTRA[MSG_ID_HIL_SENSOR]
_X_ACTUATOR = CRC_EXTRA[MSG_ID_HIL_ACTUATOR_CONTROLS]
_X_GPS = CRC_EXTRA[MSG_ID_HIL_GPS]
_X_TRUTH = CRC_EXTRA[MSG_ID_HIL_STATE_QUATERNION]
_PAD_CONTROLS = (0.0,) * N_CONTROLS


class EncodeError(ValueError):
    """A record that cannot be put on the wire (out-of-range integer, non-finite fixed-point)."""


# --------------------------------------------------------------------------- fixed point


def _fixed(value: float, scale: float, lo: int, hi: int, name: str) -> int:
    """round(value * scale) saturated to [lo, hi]; a non-finite value is an error."""
    x = value * scale
    if x != x or x in (math.inf, -math.inf):
        raise EncodeError(f"{name} = {value!r} is not finite and has no fixed-point encoding")
    v = round(x)
    return lo if v < lo else hi if v > hi else v


def _fixed_or_unknown(value: float, scale: float, hi: int, unknown: int) -> int:
    """Unsigned fixed point whose non-finite value means 'unknown' (UINT16_MAX in MAVLink)."""
    x = value * scale
    if x != x or x in (math.inf, -math.inf):
        return unknown
    v = round(x)
    return 0 if v < 0 else hi if v > hi else v


# --------------------------------------------------------------------------- payloads


def pack_actuator(r: ActuatorFrame) -> bytes:
    """Untruncated HIL_ACTUATOR_CONTROLS payload (81 B); fewer than 16 controls are
    followed by unused (zero) channels, more than 16 is an error."""
    c = r.controls
    n = len(c)
    try:
        if n == N_CONTROLS:
            return _ACTUATOR.pack(r.t_us, r.flags, *c, r.mode)
        if n > N_CONTROLS:
            raise EncodeError(f"HIL_ACTUATOR_CONTROLS has {N_CONTROLS} channels, got {n}")
        return _ACTUATOR.pack(r.t_us, r.flags, *c, *_PAD_CONTROLS[n:], r.mode)
    except (struct.error, OverflowError, TypeError) as exc:
        raise EncodeError(f"cannot encode HIL_ACTUATOR_CONTROLS from {r!r}: {exc}") from None


def pack_gps(r: GpsFrame) -> bytes:
    """Untruncated HIL_GPS payload (39 B)."""
    v = r.vel_N_m_s
    if r.cog_deg is None:
        cog = 65535
    else:
        cog = _fixed(r.cog_deg % 360.0, 100.0, 0, 36000, "GpsFrame.cog_deg") % 36000
    if r.yaw_deg is None:
        yaw = 0  # 0 = not available; north is sent as 36000
    else:
        yaw = _fixed(r.yaw_deg % 360.0, 100.0, 0, 36000, "GpsFrame.yaw_deg") or 36000
    try:
        return _GPS.pack(
            r.t_us,
            _fixed(r.lat_deg, 1e7, -(2**31), 2**31 - 1, "GpsFrame.lat_deg"),
            _fixed(r.lon_deg, 1e7, -(2**31), 2**31 - 1, "GpsFrame.lon_deg"),
            _fixed(r.alt_m, 1e3, -(2**31), 2**31 - 1, "GpsFrame.alt_m"),
            _fixed_or_unknown(r.eph_m, 100.0, 65534, 65535),
            _fixed_or_unknown(r.epv_m, 100.0, 65534, 65535),
            _fixed_or_unknown(r.ground_speed_m_s, 100.0, 65534, 65535),
            _fixed(v[0], 100.0, -32767, 32767, "GpsFrame.vel_N_m_s[0]"),
            _fixed(v[1], 100.0, -32767, 32767, "GpsFrame.vel_N_m_s[1]"),
            _fixed(v[2], 100.0, -32767, 32767, "GpsFrame.vel_N_m_s[2]"),
            cog,
            r.fix_type,
            r.satellites_visible,
            r.gps_id,
            yaw,
        )
    except (struct.error, OverflowError, TypeError) as exc:
        raise EncodeError(f"cannot encode HIL_GPS from {r!r}: {exc}") from None


def pack_truth(r: GroundTruthFrame) -> bytes:
    """Untruncated HIL_STATE_QUATERNION payload (64 B)."""
    q = r.q_NB
    w = r.omega_B_rad_s
    v = r.vel_N_m_s
    a = r.accel_B_m_s2
    to_mg = 1000.0 / STANDARD_GRAVITY_M_S2
    try:
        return _TRUTH.pack(
            r.t_us, q[0], q[1], q[2], q[3], w[0], w[1], w[2],
            _fixed(r.lat_deg, 1e7, -(2**31), 2**31 - 1, "GroundTruthFrame.lat_deg"),
            _fixed(r.lon_deg, 1e7, -(2**31), 2**31 - 1, "GroundTruthFrame.lon_deg"),
            _fixed(r.alt_m, 1e3, -(2**31), 2**31 - 1, "GroundTruthFrame.alt_m"),
            _fixed(v[0], 100.0, -32768, 32767, "GroundTruthFrame.vel_N_m_s[0]"),
            _fixed(v[1], 100.0, -32768, 32767, "GroundTruthFrame.vel_N_m_s[1]"),
            _fixed(v[2], 100.0, -32768, 32767, "GroundTruthFrame.vel_N_m_s[2]"),
            _fixed(r.ind_airspeed_m_s, 100.0, 0, 65535, "GroundTruthFrame.ind_airspeed_m_s"),
            _fixed(r.true_airspeed_m_s, 100.0, 0, 65535, "GroundTruthFrame.true_airspeed_m_s"),
            _fixed(a[0], to_mg, -32768, 32767, "GroundTruthFrame.accel_B_m_s2[0]"),
            _fixed(a[1], to_mg, -32768, 32767, "GroundTruthFrame.accel_B_m_s2[1]"),
            _fixed(a[2], to_mg, -32768, 32767, "GroundTruthFrame.accel_B_m_s2[2]"),
        )  # fmt: skip
    except (struct.error, OverflowError, TypeError, IndexError) as exc:
        raise EncodeError(f"cannot encode HIL_STATE_QUATERNION from {r!r}: {exc}") from None


class Encoder:
    """Frames records and pymavlink messages as MAVLink 2 for one sender (sysid, compid).

    Holds the sequence number (one per sender, wrapping at 256, shared by every message) and
    the optional signer (``hil_bridge.signing.Signer``), which appends the 13-byte signature
    block and sets the signed flag.

    system_id, component_id : 0..255 (the plant is 1/200, the vehicle 1/1 on the HIL link).
    """

    def __init__(self, system_id: int, component_id: int, signer: Any = None):
        for name, v in (("system_id", system_id), ("component_id", component_id)):
            if not isinstance(v, int) or not 0 <= v <= 255:
                raise ValueError(f"{name} must be an integer 0..255, got {v!r}")
        self.system_id = system_id
        self.component_id = component_id
        self.signer = signer
        self.seq = 0
        self._by_type: dict[type, Callable[[Any], bytes]] = {
            SensorFrame: self.sensor,
            ActuatorFrame: self.actuator,
            GpsFrame: self.gps,
            GroundTruthFrame: self.truth,
        }
        self._mav = mavlink.MAVLink(None, system_id, component_id)

    def frame(self, msgid: int, extra: bytes, payload: bytes) -> bytes:
        """One MAVLink 2 frame of ``payload`` (trailing zeros cut) with the next seq."""
        p = payload.rstrip(b"\0") or b"\0"
        seq = self.seq
        self.seq = (seq + 1) & 0xFF
        signer = self.signer
        if signer is None:
            core = (
                _HDR.pack(
                    len(p),
                    0,
                    0,
                    seq,
                    self.system_id,
                    self.component_id,
                    msgid & 0xFFFF,
                    msgid >> 16,
                )
                + p
            )
            return b"\xfd" + core + _CRC.pack(crc_x25(core + extra))
        core = _HDR.pack(
            len(p), IFLAG_SIGNED, 0, seq, self.system_id, self.component_id,
            msgid & 0xFFFF, msgid >> 16,
        ) + p  # fmt: skip
        return signer.sign(b"\xfd" + core + _CRC.pack(crc_x25(core + extra)))

    def sensor(self, r: SensorFrame) -> bytes:
        a = r.accel_B_m_s2
        g = r.gyro_B_rad_s
        m = r.mag_B_gauss
        try:
            p = _SENSOR.pack(
                r.t_us, a[0], a[1], a[2], g[0], g[1], g[2], m[0], m[1], m[2],
                r.abs_pressure_hPa, r.diff_pressure_hPa, r.pressure_alt_m, r.temperature_degC,
                r.fields_updated, r.sensor_id,
            )  # fmt: skip
        except (struct.error, OverflowError, TypeError, IndexError) as exc:
            raise EncodeError(f"cannot encode HIL_SENSOR from {r!r}: {exc}") from None
        return self.frame(MSG_ID_HIL_SENSOR, _X_SENSOR, p)

    def actuator(self, r: ActuatorFrame) -> bytes:
        c = r.controls
        if len(c) == N_CONTROLS:
            try:
                p = _ACTUATOR.pack(r.t_us, r.flags, *c, r.mode)
            except (struct.error, OverflowError, TypeError):
                p = pack_actuator(r)  # raises EncodeError naming the record
        else:
            p = pack_actuator(r)
        return self.frame(MSG_ID_HIL_ACTUATOR_CONTROLS, _X_ACTUATOR, p)

    def gps(self, r: GpsFrame) -> bytes:
        return self.frame(MSG_ID_HIL_GPS, _X_GPS, pack_gps(r))

    def truth(self, r: GroundTruthFrame) -> bytes:
        return self.frame(MSG_ID_HIL_STATE_QUATERNION, _X_TRUTH, pack_truth(r))

    def message(self, msg: mavlink.MAVLink_message) -> bytes:
        """Frame a pymavlink message of the common dialect (payload packed by pymavlink)."""
        msgid = msg.get_msgId()  # not msg.id: a field "id" (HIL_SENSOR, STATUSTEXT) hides it
        extra = CRC_EXTRA.get(msgid)
        if extra is None:
            raise EncodeError(f"message id {msgid} ({msg.get_type()}) is not in the common dialect")
        packed = msg.pack(self._mav)  # pymavlink's own payload packer; header redone below
        return self.frame(msgid, extra, packed[HEADER_LEN : HEADER_LEN + packed[1]])

    def encode(self, item: Any) -> bytes:
        """Frame a HIL record (fast path) or a pymavlink message."""
        fn = self._by_type.get(type(item))
        if fn is not None:
            return fn(item)
        if isinstance(item, mavlink.MAVLink_message):
            return self.message(item)
        raise TypeError(
            f"cannot send {type(item).__name__}: expected SensorFrame, ActuatorFrame, GpsFrame, "
            "GroundTruthFrame or a pymavlink MAVLink_message"
        )

"""The link's decoders of the four HIL messages (``FAST_DECODERS``: message id -> frame ->
record, or ``INVALID`` when a value the receiver uses is NaN/inf; ``invalid_reason`` says
which rule). The inverse of ``hil_bridge.codec``'s encoder, up to float32 rounding and the
fixed-point steps; a short (zero-truncated) payload is zero-extended, as MAVLink 2 says.

Pure module: no I/O, no clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from hil_bridge.payloads import (
    ACTUATOR,
    ACTUATOR_LEN,
    GPS,
    GPS_LEN,
    MSG_ID_HIL_ACTUATOR_CONTROLS,
    MSG_ID_HIL_GPS,
    MSG_ID_HIL_SENSOR,
    MSG_ID_HIL_STATE_QUATERNION,
    SENSOR,
    SENSOR_LEN,
    STANDARD_GRAVITY_M_S2,
    TRUTH,
    TRUTH_LEN,
)
from hil_bridge.records import (
    FIELDS_ACCEL,
    FIELDS_BARO,
    FIELDS_DIFF_PRESSURE,
    FIELDS_GYRO,
    FIELDS_MAG,
    ActuatorFrame,
    GpsFrame,
    GroundTruthFrame,
    SensorFrame,
    new_actuator_frame,
    new_ground_truth_frame,
    new_sensor_frame,
)
from hil_bridge.wire import HEADER_LEN, MAX_PAYLOAD_LEN

_ZEROS = bytes(MAX_PAYLOAD_LEN)


def unpack_gps(p: bytes) -> GpsFrame:
    """GpsFrame of a full-length HIL_GPS payload (65535 = unknown becomes NaN / None)."""
    t, lat, lon, alt, eph, epv, vel, vn, ve, vd, cog, fix, sats, gid, yaw = GPS.unpack_from(p)
    nan = math.nan
    return GpsFrame(
        t_us=t,
        lat_deg=lat * 1e-7,
        lon_deg=lon * 1e-7,
        alt_m=alt * 1e-3,
        vel_N_m_s=(vn * 0.01, ve * 0.01, vd * 0.01),
        ground_speed_m_s=nan if vel == 65535 else vel * 0.01,
        cog_deg=None if cog == 65535 else cog * 0.01,
        eph_m=nan if eph == 65535 else eph * 0.01,
        epv_m=nan if epv == 65535 else epv * 0.01,
        fix_type=fix,
        satellites_visible=sats,
        gps_id=gid,
        yaw_deg=None if yaw == 0 else (yaw % 36000) * 0.01,
    )


_MG_TO_M_S2 = STANDARD_GRAVITY_M_S2 * 1e-3


def _truth_record(t: tuple) -> GroundTruthFrame:
    """GroundTruthFrame of the unpacked HIL_STATE_QUATERNION fields (wire order)."""
    g = _MG_TO_M_S2
    return new_ground_truth_frame((
        t[0],  # t_us
        (t[1], t[2], t[3], t[4]),  # q_NB
        (t[5], t[6], t[7]),  # omega_B_rad_s
        t[8] * 1e-7,  # lat_deg
        t[9] * 1e-7,  # lon_deg
        t[10] * 1e-3,  # alt_m
        (t[11] * 0.01, t[12] * 0.01, t[13] * 0.01),  # vel_N_m_s
        (t[16] * g, t[17] * g, t[18] * g),  # accel_B_m_s2
        t[14] * 0.01,  # ind_airspeed_m_s
        t[15] * 0.01,  # true_airspeed_m_s
    ))  # fmt: skip


# --------------------------------------------------------------------------- validity


def invalid_reason(record: Any) -> str | None:
    """Why a decoded HIL record must not reach the plant or the controller, or None.

    HIL_SENSOR: a NaN or infinite value in a field group flagged in ``fields_updated``
    (unflagged fields carry no sample and are not checked). HIL_ACTUATOR_CONTROLS: a
    non-finite motor command (channels 0..3; PX4 may leave unused channels NaN).
    HIL_STATE_QUATERNION: a non-finite attitude or rate. HIL_GPS has only integer fields.
    """
    kind = type(record)
    if kind is SensorFrame:
        f = record.fields_updated
        s = 0.0
        if f & FIELDS_ACCEL:
            a = record.accel_B_m_s2
            s += a[0] + a[1] + a[2]
        if f & FIELDS_GYRO:
            g = record.gyro_B_rad_s
            s += g[0] + g[1] + g[2]
        if f & FIELDS_MAG:
            m = record.mag_B_gauss
            s += m[0] + m[1] + m[2]
        if f & FIELDS_BARO:
            s += record.abs_pressure_hPa + record.pressure_alt_m + record.temperature_degC
        if f & FIELDS_DIFF_PRESSURE:
            s += record.diff_pressure_hPa
        # float32 values cannot overflow a double sum: s - s is 0 unless a term is NaN/inf
        return None if s - s == 0.0 else "non-finite value in an updated HIL_SENSOR field"
    if kind is ActuatorFrame:
        c = record.controls
        s = c[0] + c[1] + c[2] + c[3]
        return None if s - s == 0.0 else "non-finite motor command in HIL_ACTUATOR_CONTROLS"
    if kind is GroundTruthFrame:
        q = record.q_NB
        w = record.omega_B_rad_s
        s = q[0] + q[1] + q[2] + q[3] + w[0] + w[1] + w[2]
        return None if s - s == 0.0 else "non-finite attitude or rate in HIL_STATE_QUATERNION"
    return None


# --------------------------------------------------------------------------- frames


def _payload(frame: bytes, size: int) -> bytes:
    n = frame[1]
    p = frame[HEADER_LEN : HEADER_LEN + n]
    return p + _ZEROS[: size - n] if n < size else p


# Fast decoders of the link's receive path: frame -> record, or INVALID when a used value
# is NaN/inf (the same rule as ``invalid_reason``, checked on the unpacked tuple first).
# Records are built with the factories of ``hil_bridge.records.record_factory``.
INVALID = object()


def _fast_sensor(frame: bytes) -> Any:
    n = frame[1]
    if n >= SENSOR_LEN:
        t = SENSOR.unpack_from(frame, HEADER_LEN)
    else:
        t = SENSOR.unpack(frame[HEADER_LEN : HEADER_LEN + n] + _ZEROS[: SENSOR_LEN - n])
    s = t[1] + t[2] + t[3] + t[4] + t[5] + t[6] + t[7] + t[8] + t[9] + t[10] + t[11] + t[12]
    s += t[13]
    r = new_sensor_frame((
        t[0], (t[1], t[2], t[3]), (t[4], t[5], t[6]), (t[7], t[8], t[9]),
        t[10], t[11], t[12], t[13], t[14], t[15],
    ))  # fmt: skip
    if s - s != 0.0 and invalid_reason(r) is not None:  # some value is NaN/inf: is it used?
        return INVALID
    return r


def _fast_actuator(frame: bytes) -> Any:
    n = frame[1]
    if n >= ACTUATOR_LEN:
        t = ACTUATOR.unpack_from(frame, HEADER_LEN)
    else:
        t = ACTUATOR.unpack(frame[HEADER_LEN : HEADER_LEN + n] + _ZEROS[: ACTUATOR_LEN - n])
    s = t[2] + t[3] + t[4] + t[5]
    if s - s != 0.0:
        return INVALID
    return new_actuator_frame((t[0], t[2:18], t[18], t[1]))


def _fast_truth(frame: bytes) -> Any:
    n = frame[1]
    if n >= TRUTH_LEN:
        t = TRUTH.unpack_from(frame, HEADER_LEN)
    else:
        t = TRUTH.unpack(frame[HEADER_LEN : HEADER_LEN + n] + _ZEROS[: TRUTH_LEN - n])
    s = t[1] + t[2] + t[3] + t[4] + t[5] + t[6] + t[7]  # attitude and rate (invalid_reason)
    if s - s != 0.0:
        return INVALID
    return _truth_record(t)


def _fast_gps(frame: bytes) -> Any:
    return unpack_gps(_payload(frame, GPS_LEN))


FAST_DECODERS: dict[int, Callable[[bytes], Any]] = {
    MSG_ID_HIL_ACTUATOR_CONTROLS: _fast_actuator,
    MSG_ID_HIL_SENSOR: _fast_sensor,
    MSG_ID_HIL_STATE_QUATERNION: _fast_truth,
    MSG_ID_HIL_GPS: _fast_gps,
}

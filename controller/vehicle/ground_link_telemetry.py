"""Ground telemetry: MAVLink messages built from a ``VehicleTelemetry`` snapshot.

Every builder returns a pymavlink message of the common dialect (MAVLink 2), or None when
the snapshot has no value for it yet (no sensor data): nothing is sent rather than zeros.
Times: ``time_boot_ms`` / ``time_usec`` are the vehicle's simulation time (``t_us``), the
clock the flight core runs on (as PX4 in SITL stamps its messages with the lockstep clock).

Stream ids are MAVLink message ids, so SET_MESSAGE_INTERVAL / REQUEST_MESSAGE address them
directly; ``DEFAULT_RATES_HZ`` holds the rates used until a ground station changes them.
"""

from __future__ import annotations

import math
from importlib import metadata
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mav

from controller.core.vehicle_api import MODE_MISSION, VehicleTelemetry
from controller.law.quat import to_euler_zyx as euler_zyx  # ATTITUDE's angles
from controller.vehicle import ground_link_streams as gs

# --- stream ids (MAVLink message ids) ---------------------------------------------------
HEARTBEAT = mav.MAVLINK_MSG_ID_HEARTBEAT  # 0
SYS_STATUS = mav.MAVLINK_MSG_ID_SYS_STATUS  # 1
ATTITUDE = mav.MAVLINK_MSG_ID_ATTITUDE  # 30
ATTITUDE_QUATERNION = mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION  # 31
MISSION_CURRENT = mav.MAVLINK_MSG_ID_MISSION_CURRENT  # 42
ATTITUDE_TARGET = mav.MAVLINK_MSG_ID_ATTITUDE_TARGET  # 83
HIGHRES_IMU = mav.MAVLINK_MSG_ID_HIGHRES_IMU  # 105
AUTOPILOT_VERSION = mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION  # 148
HOME_POSITION = mav.MAVLINK_MSG_ID_HOME_POSITION  # 242
EXTENDED_SYS_STATE = mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE  # 245
NAMED_VALUE_FLOAT = mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT  # 251
NAMED_VALUE_INT = mav.MAVLINK_MSG_ID_NAMED_VALUE_INT  # 252

# Rates until a ground station asks otherwise [Hz]; 0 = only on request (REQUEST_MESSAGE).
DEFAULT_RATES_HZ: dict[int, float] = {
    HEARTBEAT: 2.0,
    SYS_STATUS: 2.0,
    EXTENDED_SYS_STATE: 1.0,
    ATTITUDE: 50.0,
    ATTITUDE_QUATERNION: 50.0,
    ATTITUDE_TARGET: 50.0,
    HIGHRES_IMU: 50.0,
    NAMED_VALUE_FLOAT: 10.0,
    NAMED_VALUE_INT: 2.0,
    MISSION_CURRENT: 1.0,
    HOME_POSITION: 0.0,
    AUTOPILOT_VERSION: 0.0,
}
STREAM_NAMES: dict[int, str] = {
    HEARTBEAT: "HEARTBEAT",
    SYS_STATUS: "SYS_STATUS",
    EXTENDED_SYS_STATE: "EXTENDED_SYS_STATE",
    ATTITUDE: "ATTITUDE",
    ATTITUDE_QUATERNION: "ATTITUDE_QUATERNION",
    ATTITUDE_TARGET: "ATTITUDE_TARGET",
    HIGHRES_IMU: "HIGHRES_IMU",
    NAMED_VALUE_FLOAT: "NAMED_VALUE_FLOAT",
    NAMED_VALUE_INT: "NAMED_VALUE_INT",
    MISSION_CURRENT: "MISSION_CURRENT",
    HOME_POSITION: "HOME_POSITION",
    AUTOPILOT_VERSION: "AUTOPILOT_VERSION",
}

# The position, GPS, battery, output and estimator streams at PX4's rates.
DEFAULT_RATES_HZ.update(gs.RATES_HZ)
STREAM_NAMES.update(gs.NAMES)

# NAMED_VALUE_FLOAT names (<= 10 characters) of the adaptive estimates Θ̂, Λ̂, τ̂_d.
ESTIMATE_NAMES: tuple[str, ...] = (
    "theta1", "theta2", "theta3",
    "lambda1", "lambda2", "lambda3",
    "taud1", "taud2", "taud3",
)
_ESTIMATE_NAMES_B = tuple(n.encode() for n in ESTIMATE_NAMES)
ADAPTIVE_NAME = "adaptive"  # NAMED_VALUE_INT, 0/1

# SYS_STATUS sensor bits.
S_GYRO = mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
S_ACCEL = mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
S_MAG = mav.MAV_SYS_STATUS_SENSOR_3D_MAG
S_BARO = mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
S_RATE_CTRL = mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
S_ATT_CTRL = mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
S_ALT_CTRL = mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
S_MOTORS = mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
S_AHRS = mav.MAV_SYS_STATUS_AHRS
S_PREARM = mav.MAV_SYS_STATUS_PREARM_CHECK
S_GPS = mav.MAV_SYS_STATUS_SENSOR_GPS
S_GEOFENCE = mav.MAV_SYS_STATUS_GEOFENCE
S_BATTERY = mav.MAV_SYS_STATUS_SENSOR_BATTERY
_CONTROL_BITS = S_RATE_CTRL | S_ATT_CTRL | S_ALT_CTRL | S_MOTORS

# HIGHRES_IMU.fields_updated bits.
_HRI_ACCEL = 0b111
_HRI_GYRO = 0b111000
_HRI_MAG = 0b111000000
_HRI_ABS_PRESSURE = 1 << 9
_HRI_PRESSURE_ALT = 1 << 11
_HRI_TEMPERATURE = 1 << 12

MODE_FLAG_CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED  # 1
MODE_FLAG_ARMED = mav.MAV_MODE_FLAG_SAFETY_ARMED  # 128
NAN = math.nan
UINT16_MAX = 65535


class Home(NamedTuple):
    """The home (start) point: WGS-84 position [deg, deg, m AMSL]; local origin (0, 0, 0)."""

    lat_deg: float
    lon_deg: float
    alt_m: float


# PX4 SITL's default home, also the plant's GPS origin (notes/hil_protocol.md §7).
DEFAULT_HOME = Home(47.397742, 8.545594, 488.0)


def _ms(t_us: int) -> int:
    return (t_us // 1000) & 0xFFFFFFFF


def heartbeat(tel: VehicleTelemetry) -> mav.MAVLink_heartbeat_message:
    """HEARTBEAT: quadrotor, PX4 autopilot, custom mode in PX4 layout, armed bit."""
    base = MODE_FLAG_CUSTOM | (MODE_FLAG_ARMED if tel.armed else 0)
    if tel.armed:
        status = mav.MAV_STATE_ACTIVE if tel.hil_connected else mav.MAV_STATE_CRITICAL
    else:
        status = mav.MAV_STATE_STANDBY
    return mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, base, tel.mode.custom_mode, status, 3
    )


def sensor_bits(tel: VehicleTelemetry) -> tuple[int, int, int]:
    """SYS_STATUS (present, enabled, health) bits from what the snapshot holds.

    A sensor is present once it has delivered data, healthy while the HIL link is up. The
    control loops and motor outputs are present always, enabled while armed; the attitude
    estimate (AHRS) is enabled once it exists. The pre-arm check always passes: the vehicle
    accepts arming before sensor data (architecture §3).
    """
    present = _CONTROL_BITS | S_AHRS | S_PREARM
    enabled = S_PREARM
    if tel.gyro_B_rad_s is not None:
        present |= S_GYRO
    if tel.accel_B_m_s2 is not None:
        present |= S_ACCEL
    if tel.mag_B_gauss is not None:
        present |= S_MAG
    if tel.abs_pressure_hPa is not None:
        present |= S_BARO
    if tel.gps is not None:
        present |= S_GPS
    if tel.battery is not None:
        present |= S_BATTERY
    enabled |= present & (S_GYRO | S_ACCEL | S_MAG | S_BARO | S_GPS | S_BATTERY)
    if tel.q_NB is not None:
        enabled |= S_AHRS
    if tel.armed:
        enabled |= _CONTROL_BITS
    health = S_PREARM | S_GEOFENCE | (enabled if tel.hil_connected else 0)  # no fence: none
    # breached (MAVProxy's fence module says "fence breach" on a clear GEOFENCE health bit)
    return present, enabled, health


def sys_status(
    tel: VehicleTelemetry, load_permille: int, drop_rate_cpct: int, errors_comm: int
) -> mav.MAVLink_sys_status_message:
    """SYS_STATUS: sensor bits, main-loop load [0.1 %], battery (voltage [mV], current [cA],
    remaining [%]; unknown before the first measurement), link drop rate [0.01 %]."""
    present, enabled, health = sensor_bits(tel)
    return mav.MAVLink_sys_status_message(
        present, enabled, health,
        max(0, min(1000, load_permille)),
        *gs.battery_fields(tel),
        max(0, min(10000, drop_rate_cpct)), min(errors_comm, UINT16_MAX),
        0, 0, 0, 0,
    )


def extended_sys_state(tel: VehicleTelemetry) -> mav.MAVLink_extended_sys_state_message:
    landed = mav.MAV_LANDED_STATE_ON_GROUND if tel.landed else mav.MAV_LANDED_STATE_IN_AIR
    return mav.MAVLink_extended_sys_state_message(mav.MAV_VTOL_STATE_UNDEFINED, landed)


def attitude(tel: VehicleTelemetry) -> mav.MAVLink_attitude_message | None:
    """ATTITUDE: ZYX Euler angles of the estimate [rad] and body rates [rad/s]."""
    q, w = tel.q_NB, tel.omega_B_rad_s
    if q is None or w is None:
        return None
    r, p, y = euler_zyx(q)
    return mav.MAVLink_attitude_message(_ms(tel.t_us), r, p, y, w[0], w[1], w[2])


def attitude_quaternion(tel: VehicleTelemetry) -> mav.MAVLink_attitude_quaternion_message | None:
    q, w = tel.q_NB, tel.omega_B_rad_s
    if q is None or w is None:
        return None
    return mav.MAVLink_attitude_quaternion_message(
        _ms(tel.t_us), q[0], q[1], q[2], q[3], w[0], w[1], w[2], [0.0, 0.0, 0.0, 0.0]
    )


def attitude_target(tel: VehicleTelemetry) -> mav.MAVLink_attitude_target_message | None:
    """ATTITUDE_TARGET: the trajectory generator's q_c, ω_c and the collective."""
    q = tel.q_NB_cmd
    if q is None:
        return None
    w = tel.omega_B_cmd_rad_s
    mask = 0
    if w is None:
        mask = 0b111  # body rates not available: flagged as ignored
        w = (NAN, NAN, NAN)
    return mav.MAVLink_attitude_target_message(
        _ms(tel.t_us), mask, [q[0], q[1], q[2], q[3]], w[0], w[1], w[2], tel.thrust_cmd
    )


def highres_imu(tel: VehicleTelemetry) -> mav.MAVLink_highres_imu_message | None:
    """HIGHRES_IMU: the last IMU/mag/baro sample; absent fields NaN and not flagged."""
    a, g, m = tel.accel_B_m_s2, tel.gyro_B_rad_s, tel.mag_B_gauss
    if a is None and g is None:
        return None
    bits = 0
    if a is None:
        a = (NAN, NAN, NAN)
    else:
        bits |= _HRI_ACCEL
    if g is None:
        g = (NAN, NAN, NAN)
    else:
        bits |= _HRI_GYRO
    if m is None:
        m = (NAN, NAN, NAN)
    else:
        bits |= _HRI_MAG
    p, alt, temp = tel.abs_pressure_hPa, tel.pressure_alt_m, tel.temperature_degC
    if p is None:
        p = NAN
    else:
        bits |= _HRI_ABS_PRESSURE
    if alt is None:
        alt = NAN
    else:
        bits |= _HRI_PRESSURE_ALT
    if temp is None:
        temp = NAN
    else:
        bits |= _HRI_TEMPERATURE
    return mav.MAVLink_highres_imu_message(
        tel.t_us, a[0], a[1], a[2], g[0], g[1], g[2], m[0], m[1], m[2],
        p, NAN, alt, temp, bits, 0,
    )


def named_estimates(tel: VehicleTelemetry) -> list[mav.MAVLink_named_value_float_message]:
    """NAMED_VALUE_FLOAT for Θ̂ (theta1..3), Λ̂ (lambda1..3), τ̂_d (taud1..3)."""
    ms = _ms(tel.t_us)
    values = (*tel.theta_hat, *tel.lambda_hat, *tel.tau_d_hat)
    cls = mav.MAVLink_named_value_float_message
    return [cls(ms, name, v) for name, v in zip(_ESTIMATE_NAMES_B, values)]


def named_estimate(tel: VehicleTelemetry, i: int) -> mav.MAVLink_named_value_float_message:
    """The ``i``-th NAMED_VALUE_FLOAT of ``named_estimates`` alone."""
    values = (*tel.theta_hat, *tel.lambda_hat, *tel.tau_d_hat)
    return mav.MAVLink_named_value_float_message(_ms(tel.t_us), _ESTIMATE_NAMES_B[i], values[i])


def named_adaptive(tel: VehicleTelemetry) -> mav.MAVLink_named_value_int_message:
    return mav.MAVLink_named_value_int_message(
        _ms(tel.t_us), ADAPTIVE_NAME.encode(), int(tel.adaptive)
    )


def mission_current(tel: VehicleTelemetry) -> mav.MAVLink_mission_current_message:
    """MISSION_CURRENT with the PX4 convention: seq stays on the last item once complete."""
    n, cur = tel.mission_count, tel.mission_current
    in_mission = tel.mode == MODE_MISSION
    if n == 0:
        state, seq, total = mav.MISSION_STATE_NO_MISSION, 0, UINT16_MAX
    else:
        seq, total = min(cur, n - 1), n
        if cur >= n:
            state = mav.MISSION_STATE_COMPLETE
        elif in_mission:
            state = mav.MISSION_STATE_ACTIVE
        elif cur == 0:
            state = mav.MISSION_STATE_NOT_STARTED
        else:
            state = mav.MISSION_STATE_PAUSED
    return mav.MAVLink_mission_current_message(seq, total, state, 1 if in_mission else 2)


CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_FTP
)
"""What this vehicle does (FTP: the parameter file, ``ground_link_ftp``), and nothing it does
not: no FENCE, RALLY, TERRAIN, SET_POSITION_TARGET, MISSION_FENCE/RALLY, FLIGHT_TERMINATION,
COMPASS_CALIBRATION, PARAM_ENCODE_C_CAST (parameters are byte-wise)."""


def software_version() -> int:
    """quadhil's version in PX4's layout: major<<24 | minor<<16 | patch<<8 | type (0 = dev)."""
    try:
        text = metadata.version("quadhil")
    except metadata.PackageNotFoundError:
        return 0
    nums = []
    for part in text.split(".")[:3]:
        digits = "".join(ch for ch in part if ch.isdigit())
        nums.append(int(digits) if digits else 0)
    nums += [0] * (3 - len(nums))
    return (nums[0] & 0xFF) << 24 | (nums[1] & 0xFF) << 16 | (nums[2] & 0xFF) << 8


def autopilot_version() -> mav.MAVLink_autopilot_version_message:
    """AUTOPILOT_VERSION: capabilities (byte-wise params, MISSION_INT, MAVLink 2, ...).

    No hardware: board, vendor, product and UID are 0 ("not provided").
    """
    zeros8 = [0] * 8
    return mav.MAVLink_autopilot_version_message(
        CAPABILITIES, software_version(), 0, 0, 0, zeros8, zeros8, zeros8, 0, 0, 0, [0] * 18
    )

"""Position, GPS, battery, outputs and estimator streams, as PX4 sends them to a ground station.

Rates: PX4's defaults of a ground-station link, ``MAVLINK_MODE_NORMAL`` (the mode of PX4
SITL's UDP GCS instance), from the ``streams_mode_normal`` list of PX4-Autopilot
``src/modules/mavlink/mavlink_main.cpp`` (commit 002d0ab4): GLOBAL_POSITION_INT 5 Hz,
GPS_RAW_INT 5 Hz, VFR_HUD 4 Hz, LOCAL_POSITION_NED 1 Hz, ALTITUDE 1 Hz, SERVO_OUTPUT_RAW_0
1 Hz, HOME_POSITION 0.5 Hz, BATTERY_STATUS 0.5 Hz, ESTIMATOR_STATUS 0.5 Hz. (The older
streams of ``ground_link_telemetry`` keep their faster rates: the attitude at 50 Hz is what
MAVSDK clients of this rig fly on.)

What feeds what (honestly: this vehicle's estimator is attitude + height only):

* horizontal position and velocity: the last HIL_GPS fix itself, projected about the local
  origin (no GPS-aided horizontal estimate exists); nothing is sent before the first fix;
* height, vertical speed: the estimator's (baro complementary filter, or the truth option);
  altitude AMSL = origin altitude + height;
* heading: the estimate's yaw; battery: the plant's BATTERY_STATUS on the HIL link
  (``plant.model.battery``); outputs: the ESC commands u in [0, 1] as PWM 1000 + 1000 u µs
  (PX4's PWM_MAIN_MIN/MAX defaults).

Home (``HomeTracker``): the configured origin (the plant's GPS origin) until the vehicle
arms; on each arming it is reset to where the vehicle is (as PX4's commander does), and
HOME_POSITION is sent at once.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mav

from controller.core.vehicle_api import VehicleTelemetry
from controller.law.quat import to_euler_zyx

GLOBAL_POSITION_INT = mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT  # 33
LOCAL_POSITION_NED = mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED  # 32
GPS_RAW_INT = mav.MAVLINK_MSG_ID_GPS_RAW_INT  # 24
VFR_HUD = mav.MAVLINK_MSG_ID_VFR_HUD  # 74
ALTITUDE = mav.MAVLINK_MSG_ID_ALTITUDE  # 141
SERVO_OUTPUT_RAW = mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW  # 36
HOME_POSITION = mav.MAVLINK_MSG_ID_HOME_POSITION  # 242
BATTERY_STATUS = mav.MAVLINK_MSG_ID_BATTERY_STATUS  # 147
ESTIMATOR_STATUS = mav.MAVLINK_MSG_ID_ESTIMATOR_STATUS  # 230

RATES_HZ: dict[int, float] = {
    GLOBAL_POSITION_INT: 5.0,
    GPS_RAW_INT: 5.0,
    VFR_HUD: 4.0,
    LOCAL_POSITION_NED: 1.0,
    ALTITUDE: 1.0,
    SERVO_OUTPUT_RAW: 1.0,
    HOME_POSITION: 0.5,
    BATTERY_STATUS: 0.5,
    ESTIMATOR_STATUS: 0.5,
}
NAMES: dict[int, str] = {
    GLOBAL_POSITION_INT: "GLOBAL_POSITION_INT",
    GPS_RAW_INT: "GPS_RAW_INT",
    VFR_HUD: "VFR_HUD",
    LOCAL_POSITION_NED: "LOCAL_POSITION_NED",
    ALTITUDE: "ALTITUDE",
    SERVO_OUTPUT_RAW: "SERVO_OUTPUT_RAW",
    HOME_POSITION: "HOME_POSITION",
    BATTERY_STATUS: "BATTERY_STATUS",
    ESTIMATOR_STATUS: "ESTIMATOR_STATUS",
}

EARTH_RADIUS_M = 6_371_000.0  # PX4's CONSTANTS_RADIUS_OF_EARTH
UINT16_MAX = 65535
_NAN = math.nan


def local_ne_m(lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float
               ) -> tuple[float, float]:
    """(north, east) [m] of a WGS-84 point about an origin, on PX4's sphere (equirectangular:
    below 1 mm from PX4's azimuthal projection within a kilometre of the origin)."""
    north = math.radians(lat_deg - lat0_deg) * EARTH_RADIUS_M
    east = math.radians(lon_deg - lon0_deg) * EARTH_RADIUS_M * math.cos(math.radians(lat0_deg))
    return north, east


class HomeState(NamedTuple):
    """Home: WGS-84 [deg, deg, m AMSL] and its position in the local NED frame [m]."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    x_m: float
    y_m: float
    z_m: float
    t_us: int


class HomeTracker:
    """Home as PX4 keeps it: the origin at first, reset on every arming (see module doc).

    origin : the local frame's origin (an object with lat_deg, lon_deg, alt_m).
    """

    def __init__(self, origin) -> None:
        self.origin = origin
        self.home = HomeState(origin.lat_deg, origin.lon_deg, origin.alt_m, 0.0, 0.0, 0.0, 0)
        self._armed = False
        self._from_fix = False

    def update(self, tel: VehicleTelemetry) -> bool:
        """Follow the armed state; True when home was just reset (send HOME_POSITION)."""
        was, self._armed = self._armed, tel.armed
        if not tel.armed or (was and (self._from_fix or tel.gps is None)):
            return False  # armed before the first fix: home is set again at the first fix
        self._from_fix = tel.gps is not None
        o = self.origin
        h = tel.height_m if tel.height_m is not None else 0.0
        gps = tel.gps
        if gps is not None:
            lat, lon = gps.lat_deg, gps.lon_deg
            x, y = local_ne_m(lat, lon, o.lat_deg, o.lon_deg)
        else:
            lat, lon, x, y = o.lat_deg, o.lon_deg, 0.0, 0.0
        self.home = HomeState(lat, lon, o.alt_m + h, x, y, -h, tel.t_us)
        return True


def _ms(t_us: int) -> int:
    return (t_us // 1000) & 0xFFFFFFFF


def _heading_cdeg(tel: VehicleTelemetry) -> int:
    if tel.q_NB is None:
        return UINT16_MAX
    return round(math.degrees(to_euler_zyx(tel.q_NB)[2]) % 360.0 * 100.0) % 36000


def global_position_int(tel: VehicleTelemetry, home: HomeTracker):
    """GLOBAL_POSITION_INT: GPS lat/lon, estimated altitude, GPS horizontal velocity."""
    gps = tel.gps
    if gps is None or tel.height_m is None:
        return None
    h = tel.height_m
    o = home.origin
    v = gps.vel_N_m_s
    vz = -(tel.vz_up_m_s or 0.0)
    return mav.MAVLink_global_position_int_message(
        _ms(tel.t_us), round(gps.lat_deg * 1e7), round(gps.lon_deg * 1e7),
        round((o.alt_m + h) * 1000.0), round((o.alt_m + h - home.home.alt_m) * 1000.0),
        round(v[0] * 100.0), round(v[1] * 100.0), round(vz * 100.0), _heading_cdeg(tel),
    )


def local_position_ned(tel: VehicleTelemetry, home: HomeTracker):
    """LOCAL_POSITION_NED: x, y from the GPS fix about the origin; z, vz estimated."""
    gps = tel.gps
    if gps is None or tel.height_m is None:
        return None
    o = home.origin
    x, y = local_ne_m(gps.lat_deg, gps.lon_deg, o.lat_deg, o.lon_deg)
    v = gps.vel_N_m_s
    return mav.MAVLink_local_position_ned_message(
        _ms(tel.t_us), x, y, -tel.height_m, v[0], v[1], -(tel.vz_up_m_s or 0.0)
    )


def gps_raw_int(tel: VehicleTelemetry):
    """GPS_RAW_INT: the fix as received (eph/epv: the accuracies in cm, as HIL_GPS carries)."""
    g = tel.gps
    if g is None:
        return None
    cog = UINT16_MAX if g.cog_deg is None else round(g.cog_deg * 100.0) % 36000
    return mav.MAVLink_gps_raw_int_message(
        g.t_us, g.fix_type, round(g.lat_deg * 1e7), round(g.lon_deg * 1e7),
        round(g.alt_m * 1000.0), min(UINT16_MAX, round(g.eph_m * 100.0)),
        min(UINT16_MAX, round(g.epv_m * 100.0)), round(g.ground_speed_m_s * 100.0), cog,
        g.satellites_visible, 0, round(g.eph_m * 1000.0), round(g.epv_m * 1000.0), 0, 0, 0,
    )


def vfr_hud(tel: VehicleTelemetry, home: HomeTracker):
    """VFR_HUD: ground speed (GPS) as air speed too (no wind, no airspeed sensor), heading,
    collective [%], altitude AMSL and climb rate (estimated)."""
    if tel.height_m is None:
        return None
    g = tel.gps
    speed = g.ground_speed_m_s if g is not None else 0.0
    heading = _heading_cdeg(tel)
    return mav.MAVLink_vfr_hud_message(
        speed, speed, 0 if heading == UINT16_MAX else heading // 100,
        round(tel.thrust_cmd * 100.0), home.origin.alt_m + tel.height_m, tel.vz_up_m_s or 0.0,
    )


def altitude(tel: VehicleTelemetry, home: HomeTracker):
    """ALTITUDE: the estimated height as monotonic, AMSL, local and relative-to-home
    altitude; terrain and bottom clearance unknown (NaN)."""
    h = tel.height_m
    if h is None:
        return None
    amsl = home.origin.alt_m + h
    return mav.MAVLink_altitude_message(
        tel.t_us, h, amsl, h, amsl - home.home.alt_m, _NAN, _NAN
    )


def home_position(tel: VehicleTelemetry, home: HomeTracker):
    """HOME_POSITION: home in WGS-84 and in the local frame, level, heading north."""
    hs = home.home
    return mav.MAVLink_home_position_message(
        round(hs.lat_deg * 1e7), round(hs.lon_deg * 1e7), round(hs.alt_m * 1000.0),
        hs.x_m, hs.y_m, hs.z_m, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, tel.t_us,
    )


def battery_status(tel: VehicleTelemetry):
    """BATTERY_STATUS as measured (pack voltage in cell 1, others unknown)."""
    b = tel.battery
    if b is None:
        return None
    return mav.MAVLink_battery_status_message(
        0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, 32767,
        [min(65534, round(b.voltage_V * 1000.0))] + [UINT16_MAX] * 9,
        min(32767, round(b.current_A * 100.0)), round(b.consumed_mAh), -1,
        round(b.remaining * 100.0),
    )


def battery_fields(tel: VehicleTelemetry) -> tuple[int, int, int]:
    """SYS_STATUS voltage_battery [mV], current_battery [cA], battery_remaining [%]
    (UINT16_MAX, -1, -1 when not measured)."""
    b = tel.battery
    if b is None:
        return UINT16_MAX, -1, -1
    return (min(65534, round(b.voltage_V * 1000.0)), min(32767, round(b.current_A * 100.0)),
            round(b.remaining * 100.0))


def servo_output_raw(tel: VehicleTelemetry):
    """SERVO_OUTPUT_RAW (port 0): the four ESC commands as PWM 1000 + 1000 u [µs]."""
    u = tel.motor_u
    if u is None:
        return None
    pwm = [round(1000.0 + 1000.0 * min(1.0, max(0.0, x))) for x in u]
    return mav.MAVLink_servo_output_raw_message(
        tel.t_us & 0xFFFFFFFF, 0, *pwm, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    )


def estimator_status(tel: VehicleTelemetry):
    """ESTIMATOR_STATUS: attitude, vertical velocity and absolute height are estimated; the
    horizontal flags are set while a GPS fix is used for the position (the fix itself)."""
    if tel.q_NB is None:
        return None
    flags = mav.ESTIMATOR_ATTITUDE
    if tel.height_m is not None:
        flags |= mav.ESTIMATOR_VELOCITY_VERT | mav.ESTIMATOR_POS_VERT_ABS
    g = tel.gps
    if g is not None and g.fix_type >= 3:
        flags |= (mav.ESTIMATOR_VELOCITY_HORIZ | mav.ESTIMATOR_POS_HORIZ_REL
                  | mav.ESTIMATOR_POS_HORIZ_ABS)
    eph = g.eph_m if g is not None else 0.0
    return mav.MAVLink_estimator_status_message(
        tel.t_us, flags, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, eph, 0.0
    )


BUILDERS = {
    GLOBAL_POSITION_INT: global_position_int,
    LOCAL_POSITION_NED: local_position_ned,
    VFR_HUD: vfr_hud,
    ALTITUDE: altitude,
    HOME_POSITION: home_position,
}
"""Builders that need the home tracker (``fn(tel, home)``)."""
SIMPLE_BUILDERS = {
    GPS_RAW_INT: gps_raw_int,
    BATTERY_STATUS: battery_status,
    SERVO_OUTPUT_RAW: servo_output_raw,
    ESTIMATOR_STATUS: estimator_status,
}
"""Builders of the snapshot alone (``fn(tel)``)."""

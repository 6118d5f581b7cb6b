"""GPS: NED position and velocity around a home latitude/longitude, with white noise.

Local NED <-> WGS-84 uses PX4's own map projection (``MapProjection``: azimuthal equidistant
on a sphere of radius 6 371 000 m), so the local position PX4's estimator computes from our
fixes is our NED position. Altitude is the home altitude minus the down coordinate.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from plant.noise import NormalRows
from plant.params import SensorParams

EARTH_RADIUS_M = 6371000.0  # PX4 CONSTANTS_RADIUS_OF_EARTH

Vec3 = tuple[float, float, float]


def reproject(north_m: float, east_m: float, lat0_deg: float, lon0_deg: float
              ) -> tuple[float, float]:
    """Local (north, east) [m] around (lat0, lon0) -> (lat, lon) [deg] (PX4 reproject)."""
    lat0 = math.radians(lat0_deg)
    x = north_m / EARTH_RADIUS_M
    y = east_m / EARTH_RADIUS_M
    c = math.hypot(x, y)
    if c == 0.0:
        return lat0_deg, lon0_deg
    sin_c, cos_c = math.sin(c), math.cos(c)
    sin_lat0, cos_lat0 = math.sin(lat0), math.cos(lat0)
    lat = math.asin(cos_c * sin_lat0 + x * sin_c * cos_lat0 / c)
    lon = math.radians(lon0_deg) + math.atan2(
        y * sin_c, c * cos_lat0 * cos_c - x * sin_lat0 * sin_c
    )
    return math.degrees(lat), math.degrees(lon)


def project(lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float
            ) -> tuple[float, float]:
    """(lat, lon) [deg] -> local (north, east) [m] around (lat0, lon0) (PX4 project)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    lat0, lon0 = math.radians(lat0_deg), math.radians(lon0_deg)
    sin_lat, cos_lat = math.sin(lat), math.cos(lat)
    cos_d_lon = math.cos(lon - lon0)
    arg = math.sin(lat0) * sin_lat + math.cos(lat0) * cos_lat * cos_d_lon
    arg = max(-1.0, min(1.0, arg))
    c = math.acos(arg)
    k = c / math.sin(c) if abs(c) > 0.0 else 1.0
    north = k * (math.cos(lat0) * sin_lat - math.sin(lat0) * cos_lat * cos_d_lon) * EARTH_RADIUS_M
    east = k * cos_lat * math.sin(lon - lon0) * EARTH_RADIUS_M
    return north, east


class GpsFix(NamedTuple):
    """One fix: WGS-84 position, NED velocity, accuracies [m]."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_N_m_s: Vec3
    ground_speed_m_s: float
    cog_deg: float | None
    eph_m: float
    epv_m: float
    satellites: int


class Gps:
    """Seeded GPS receiver (sampled at ``params.gps_rate_hz`` by the simulator).

    Position noise σ_h (north, east), σ_v (down) [m], velocity noise σ_vel [m/s], white per
    fix. The reported accuracies eph/epv are those σ (at least 1 cm, the field resolution).
    """

    def __init__(self, params: SensorParams, rng: np.random.Generator):
        self.params = params
        self._noise = NormalRows(rng, 6)
        self._sh = params.gps_horizontal_noise_m
        self._sv = params.gps_vertical_noise_m
        self._svel = params.gps_velocity_noise_m_s

    def sample(self, p_N_m: Vec3, v_N_m_s: Vec3) -> GpsFix:
        """The fix of a true NED position and velocity (relative to the home)."""
        n = self._noise.next()
        prm = self.params
        north = p_N_m[0] + self._sh * n[0]
        east = p_N_m[1] + self._sh * n[1]
        down = p_N_m[2] + self._sv * n[2]
        lat, lon = reproject(north, east, prm.home_lat_deg, prm.home_lon_deg)
        vn = v_N_m_s[0] + self._svel * n[3]
        ve = v_N_m_s[1] + self._svel * n[4]
        vd = v_N_m_s[2] + self._svel * n[5]
        speed = math.hypot(vn, ve)
        cog = math.degrees(math.atan2(ve, vn)) % 360.0 if speed > 0.1 else None
        return GpsFix(
            lat, lon, prm.home_alt_m - down, (vn, ve, vd), speed, cog,
            max(self._sh, 0.01), max(self._sv, 0.01), prm.gps_satellites,
        )

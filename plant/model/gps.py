"""GPS: NED position and velocity around a home latitude/longitude, with a wandering bias
and filtered receiver noise (the error model of ``Gps``).

Local NED <-> WGS-84 uses PX4's own map projection (``MapProjection``: azimuthal equidistant
on a sphere of radius 6 371 000 m), so the local position PX4's estimator computes from our
fixes is our NED position. Altitude is the home altitude minus the down coordinate.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from plant.model.noise import NormalRows
from plant.model.params import SensorParams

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


def gauss_markov_step(x: float, a: float, drive: float, n: float) -> float:
    """One step of x_{k+1} = a x_k + drive n (first-order Gauss-Markov, exact for a period Δt:
    a = exp(−Δt/τ), drive = σ sqrt(1 − a²) keeps the stationary σ)."""
    return a * x + drive * n


class Gps:
    """Seeded GPS receiver (sampled every 1/``params.gps_rate_hz`` by the simulator).

    Per axis (north, east, down) the position error is the sum of two first-order
    Gauss-Markov processes, each drawn at power-on from its stationary distribution:

    * a slowly wandering bias (stationary σ_b ``gps_bias_horizontal_m`` /
      ``gps_bias_vertical_m``, correlation time ``gps_bias_time_s``): on the time scale of a
      flight a random walk of density σ_b sqrt(2/τ_b) (Gazebo's GPS plugin: a random-walk
      bias with a correlation time);
    * receiver noise, white noise low-pass filtered with ``gps_noise_time_s`` (the tracking
      loop's smoothing), σ ``gps_horizontal_noise_m`` / ``gps_vertical_noise_m`` per fix.

    A fix is the truth plus both, so consecutive fixes agree to centimetres while the absolute
    position is off by the bias (as on a real receiver); an estimator that takes its
    altitude reference from one fix (EKF2 with GNSS height) is then off by the bias's drift
    since, not by a whole white-noise draw. Velocity noise is white, σ_vel per fix. The
    reported accuracies eph/epv are the total σ, sqrt(σ_b² + σ²) (at least 1 cm).
    """

    def __init__(self, params: SensorParams, rng: np.random.Generator):
        self.params = params
        dt = 1.0 / params.gps_rate_hz
        self._svel = params.gps_velocity_noise_m_s
        sigma_b = (params.gps_bias_horizontal_m, params.gps_bias_horizontal_m,
                   params.gps_bias_vertical_m)
        sigma_n = (params.gps_horizontal_noise_m, params.gps_horizontal_noise_m,
                   params.gps_vertical_noise_m)
        a_b = math.exp(-dt / params.gps_bias_time_s)
        a_n = math.exp(-dt / params.gps_noise_time_s) if params.gps_noise_time_s > 0 else 0.0
        self._a = (a_b, a_n)
        self._drive_b = tuple(s * math.sqrt(1.0 - a_b * a_b) for s in sigma_b)
        self._drive_n = tuple(s * math.sqrt(1.0 - a_n * a_n) for s in sigma_n)
        on = rng.standard_normal(6).tolist()  # power-on states (stationary)
        self._bias = [sigma_b[i] * on[i] for i in range(3)]
        self._fast = [sigma_n[i] * on[3 + i] for i in range(3)]
        self._noise = NormalRows(rng, 9)
        self.eph_m = max(math.hypot(sigma_b[0], sigma_n[0]), 0.01)
        self.epv_m = max(math.hypot(sigma_b[2], sigma_n[2]), 0.01)

    @property
    def error_N_m(self) -> Vec3:
        """The position error of the next fix before its noise step, NED [m]."""
        b, f = self._bias, self._fast
        return (b[0] + f[0], b[1] + f[1], b[2] + f[2])

    def sample(self, p_N_m: Vec3, v_N_m_s: Vec3) -> GpsFix:
        """The fix of a true NED position and velocity (relative to the home); then the
        error processes step one fix period."""
        n = self._noise.next()
        prm = self.params
        b, f = self._bias, self._fast
        north = p_N_m[0] + b[0] + f[0]
        east = p_N_m[1] + b[1] + f[1]
        down = p_N_m[2] + b[2] + f[2]
        a_b, a_n = self._a
        for i in range(3):
            b[i] = gauss_markov_step(b[i], a_b, self._drive_b[i], n[i])
            f[i] = gauss_markov_step(f[i], a_n, self._drive_n[i], n[3 + i])
        lat, lon = reproject(north, east, prm.home_lat_deg, prm.home_lon_deg)
        vn = v_N_m_s[0] + self._svel * n[6]
        ve = v_N_m_s[1] + self._svel * n[7]
        vd = v_N_m_s[2] + self._svel * n[8]
        speed = math.hypot(vn, ve)
        cog = math.degrees(math.atan2(ve, vn)) % 360.0 if speed > 0.1 else None
        return GpsFix(
            lat, lon, prm.home_alt_m - down, (vn, ve, vd), speed, cog,
            self.eph_m, self.epv_m, prm.gps_satellites,
        )

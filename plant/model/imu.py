"""IMU model: specific force and angular rate in body FRD with white noise, turn-on bias and
bias random walk (DESIGN §5; Gazebo's integrating-sampler discretisation).

For a sample period Δt and per axis:

    gyro_k  = ω_k + b_g,k + σ_g n_k,   σ_g = N_g / sqrt(Δt),   b_g,k+1 = b_g,k + N_bg sqrt(Δt) m_k
    accel_k = f_k + b_a,k + σ_a n_k,   σ_a = N_a / sqrt(Δt),   b_a,k+1 = b_a,k + N_ba sqrt(Δt) m_k

with b_·,0 drawn once per run (turn-on bias, σ as configured), n, m ~ N(0, 1) from the
injected generator. Outputs saturate at the configured ranges like a real part.
"""

from __future__ import annotations

import math

import numpy as np

from plant.model.noise import NormalRows
from plant.model.params import SensorParams

Vec3 = tuple[float, float, float]


class Imu:
    """Seeded IMU sampled every ``dt_s``.

    params : noise densities, turn-on biases, random walks, ranges.
    dt_s : sample period [s] (the plant tick).
    rng : seeded generator; its first 6 draws are the turn-on biases (gyro x, y, z, then
        accel x, y, z).
    """

    def __init__(self, params: SensorParams, dt_s: float, rng: np.random.Generator):
        if not dt_s > 0.0:
            raise ValueError(f"IMU sample period dt_s = {dt_s!r} must be > 0")
        self.params = params
        self.dt_s = dt_s
        root = math.sqrt(dt_s)
        self.gyro_sigma_rad_s = params.gyro_noise_density_rad_s_sqrtHz / root
        self.accel_sigma_m_s2 = params.accel_noise_density_m_s2_sqrtHz / root
        self._gyro_walk = params.gyro_bias_random_walk_rad_s2_sqrtHz * root
        self._accel_walk = params.accel_bias_random_walk_m_s3_sqrtHz * root
        on = rng.standard_normal(6).tolist()
        sg, sa = params.gyro_bias_turn_on_rad_s, params.accel_bias_turn_on_m_s2
        self._bg = [sg * on[0], sg * on[1], sg * on[2]]
        self._ba = [sa * on[3], sa * on[4], sa * on[5]]
        self._walks = (self._gyro_walk > 0.0, self._accel_walk > 0.0)
        width = 6 + 3 * self._walks[0] + 3 * self._walks[1]
        self._noise = NormalRows(rng, width)
        self._grange = params.gyro_range_rad_s
        self._arange = params.accel_range_m_s2

    @property
    def gyro_bias_rad_s(self) -> Vec3:
        """Current gyro bias b_g (turn-on plus walk), FRD [rad/s]."""
        return (self._bg[0], self._bg[1], self._bg[2])

    @property
    def accel_bias_m_s2(self) -> Vec3:
        """Current accelerometer bias b_a, FRD [m/s²]."""
        return (self._ba[0], self._ba[1], self._ba[2])

    def sample(self, specific_force_B_m_s2: Vec3, omega_B_rad_s: Vec3) -> tuple[Vec3, Vec3]:
        """One sample: (accel FRD [m/s²], gyro FRD [rad/s]) from the true specific force and
        rate; then the biases walk one step."""
        n = self._noise.next()
        sa, sg = self.accel_sigma_m_s2, self.gyro_sigma_rad_s
        ba, bg = self._ba, self._bg
        ar, gr = self._arange, self._grange
        f = specific_force_B_m_s2
        w = omega_B_rad_s
        ax = f[0] + ba[0] + sa * n[0]
        ay = f[1] + ba[1] + sa * n[1]
        az = f[2] + ba[2] + sa * n[2]
        gx = w[0] + bg[0] + sg * n[3]
        gy = w[1] + bg[1] + sg * n[4]
        gz = w[2] + bg[2] + sg * n[5]
        k = 6
        if self._walks[0]:
            s = self._gyro_walk
            bg[0] += s * n[6]
            bg[1] += s * n[7]
            bg[2] += s * n[8]
            k = 9
        if self._walks[1]:
            s = self._accel_walk
            ba[0] += s * n[k]
            ba[1] += s * n[k + 1]
            ba[2] += s * n[k + 2]
        # saturation at the ranges (written out: every tick)
        return (
            (ar if ax > ar else (-ar if ax < -ar else ax),
             ar if ay > ar else (-ar if ay < -ar else ay),
             ar if az > ar else (-ar if az < -ar else az)),
            (gr if gx > gr else (-gr if gx < -gr else gx),
             gr if gy > gr else (-gr if gy < -gr else gy),
             gr if gz > gr else (-gr if gz < -gr else gz)),
        )


"""Magnetometer: the Earth field of the home location rotated into the body, plus white noise.

Field in NED [gauss] from strength F, declination D (east of north) and inclination I (down
from the horizontal): B_N = F (cos I cos D, cos I sin D, sin I). The body reads
B_B = R(q_NB)ᵀ B_N + σ n with σ = N / sqrt(Δt) at ``mag_rate_hz`` (100 Hz).
Defaults are the field PX4's own WMM tables give at its default home (Zurich): declination
3.406°, inclination 63.157°, 0.4824 gauss, as EKF2 logs them (``EKF2_MAG_DECL``,
``estimator_status.mag_inclination_ref_deg`` / ``mag_strength_ref_gs``), so PX4's heading
and field checks agree with the plant to the table's precision (3.0° put a 0.4° yaw error
into every PX4 flight).
"""

from __future__ import annotations

import math

import numpy as np

from plant.model.frames import Quat, rotate_inv
from plant.model.noise import NormalRows
from plant.model.params import SensorParams

Vec3 = tuple[float, float, float]


def earth_field_N_gauss(strength_gauss: float, declination_deg: float,
                        inclination_deg: float) -> Vec3:
    """Earth magnetic field in NED [gauss]."""
    d = math.radians(declination_deg)
    i = math.radians(inclination_deg)
    return (
        strength_gauss * math.cos(i) * math.cos(d),
        strength_gauss * math.cos(i) * math.sin(d),
        strength_gauss * math.sin(i),
    )


class Mag:
    """Seeded magnetometer sampled at ``params.mag_rate_hz``."""

    def __init__(self, params: SensorParams, rng: np.random.Generator):
        self.params = params
        self.field_N_gauss = earth_field_N_gauss(
            params.mag_strength_gauss, params.mag_declination_deg, params.mag_inclination_deg
        )
        self.sigma_gauss = params.mag_noise_density_gauss_sqrtHz * math.sqrt(params.mag_rate_hz)
        self._noise = NormalRows(rng, 3)

    def sample(self, q_NB: Quat) -> Vec3:
        """Field in body FRD [gauss] at attitude q_NB."""
        b = rotate_inv(q_NB, self.field_N_gauss)
        n = self._noise.next()
        s = self.sigma_gauss
        return (b[0] + s * n[0], b[1] + s * n[1], b[2] + s * n[2])

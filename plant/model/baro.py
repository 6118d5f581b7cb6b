"""Barometer: ISA static pressure of the altitude with white noise and optional drift.

International Standard Atmosphere, troposphere (below 11 km):
p(h) = p0 (1 − L h / T0)^(g0 M / (R L)), T(h) = T0 − L h, with p0 = 101325 Pa,
T0 = 288.15 K, L = 0.0065 K/m, g0 M / (R L) = 5.25588. The reported pressure altitude
inverts the same law from the measured pressure. Sampled at ``baro_rate_hz`` (50 Hz, like
Gazebo's plugin), noise σ = ``baro_noise_Pa`` per sample (1 Pa RMS ≈ 8 cm).
"""

from __future__ import annotations

import numpy as np

from plant.model.noise import NormalRows
from plant.model.params import SensorParams

P0_PA = 101325.0
T0_K = 288.15
LAPSE_K_M = 0.0065
EXPONENT = 5.25588  # g0 M / (R L)
KELVIN = 273.15


def isa_pressure_Pa(alt_m: float) -> float:
    """Static pressure [Pa] at an altitude above MSL [m]."""
    return P0_PA * (1.0 - LAPSE_K_M * alt_m / T0_K) ** EXPONENT


def isa_altitude_m(pressure_Pa: float) -> float:
    """Pressure altitude [m] of a static pressure [Pa] (inverse of ``isa_pressure_Pa``)."""
    return T0_K / LAPSE_K_M * (1.0 - (pressure_Pa / P0_PA) ** (1.0 / EXPONENT))


def isa_temperature_degC(alt_m: float) -> float:
    """ISA air temperature [°C] at an altitude above MSL [m]."""
    return T0_K - LAPSE_K_M * alt_m - KELVIN


class Baro:
    """Seeded barometer.

    params : ``baro_noise_Pa`` (σ per sample), ``baro_drift_Pa_s``.
    rng : seeded generator.
    """

    def __init__(self, params: SensorParams, rng: np.random.Generator):
        self.params = params
        self._sigma = params.baro_noise_Pa
        self._drift = params.baro_drift_Pa_s
        self._noise = NormalRows(rng, 1)

    def sample(self, t_s: float, alt_msl_m: float) -> tuple[float, float, float]:
        """(abs_pressure [hPa], pressure_alt [m], temperature [°C]) at time ``t_s`` [s] and
        the true altitude above MSL."""
        p = isa_pressure_Pa(alt_msl_m) + self._drift * t_s + self._sigma * self._noise.next()[0]
        return (p * 0.01, isa_altitude_m(p), isa_temperature_degC(alt_msl_m))

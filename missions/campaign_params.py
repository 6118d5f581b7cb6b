"""What a campaign may vary, and the distributions it draws them from: pure functions.

A campaign parameter is a name of the campaign file's ``[parameters]`` table; applied to a
flight it changes the base mission's tables (``apply_parameters``): the true vehicle
(``[vehicle]``), the sensor models (``[sensors]``, as scale factors of the base values), the
mission seed, or an event at the campaign's perturbation time (payload, disturbance torque,
motor efficiency). The controller's design model (``[design]``) is never varied: it is the
"roughly estimated" model the law was given, the point of the paper.

A value is drawn from one uniform number u in [0, 1) of a generator seeded by
(campaign seed, sample, CRC-32 of the parameter name) alone, so sample k draws the same values
whatever the engine, the number of workers, the order flights finish in, or the other
parameters the file lists.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any

import numpy as np

DISTRIBUTIONS = ("uniform", "normal", "log-uniform", "choice")
SEED_MAX = 2**32 - 1


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter a campaign may vary: ``name`` [``unit``] and what it does to a flight."""

    name: str
    unit: str
    meaning: str
    integer: bool = False


_VEHICLE_SCALARS = ("mass_kg", "thrust_coefficient_N_s2_rad2", "moment_coefficient_m")
_SENSOR_SCALES = {
    "gyro_noise_scale": ("gyro_noise_density_rad_s_sqrtHz",),
    "gyro_bias_scale": ("gyro_bias_turn_on_rad_s", "gyro_bias_random_walk_rad_s2_sqrtHz"),
    "accel_noise_scale": ("accel_noise_density_m_s2_sqrtHz",),
    "accel_bias_scale": ("accel_bias_turn_on_m_s2", "accel_bias_random_walk_m_s3_sqrtHz"),
}
_AXES = "xyz"

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("mass_kg", "kg", "true mass m (without payload)"),
    *(
        ParameterSpec(f"inertia_{a}_kg_m2", "kg m²", f"true inertia J_{a}{a}, body FRD")
        for a in _AXES
    ),
    ParameterSpec("thrust_coefficient_N_s2_rad2", "N/(rad/s)²", "true c_f of f = c_f ω² (12)"),
    ParameterSpec("moment_coefficient_m", "m", "true c_m of τ = ±c_m f (13)"),
    ParameterSpec("motor_time_constant_s", "s", "true motor lag T_M (11)"),
    *(
        ParameterSpec(f"motor_efficiency_{i}", "1", f"thrust factor of motor {i} (paper order)")
        for i in range(1, 5)
    ),
    ParameterSpec("payload_mass_kg", "kg", "payload attached at the perturbation time (0: none)"),
    *(ParameterSpec(f"payload_{a}_m", "m", f"payload position {a}, body FRD") for a in _AXES),
    *(
        ParameterSpec(f"disturbance_{a}_N_m", "N m", f"torque about body {a} to the end")
        for a in _AXES
    ),
    *(
        ParameterSpec(name, "1", "scale of the base " + " and ".join(keys))
        for name, keys in _SENSOR_SCALES.items()
    ),
    ParameterSpec("seed", "1", "mission seed (sensor noise and biases)", integer=True),
)
PARAMETER_NAMES = tuple(p.name for p in PARAMETERS)
_SPECS = {p.name: p for p in PARAMETERS}


def parameter_spec(name: str) -> ParameterSpec:
    return _SPECS[name]


# -- distributions ------------------------------------------------------------------------
@dataclass(frozen=True)
class Distribution:
    """uniform [lo, hi]; normal (mean, std) truncated to [lo, hi] (±inf: not truncated);
    log-uniform [lo, hi] with lo > 0; choice among ``values`` (equally likely)."""

    kind: str
    lo: float = -math.inf
    hi: float = math.inf
    mean: float = 0.0
    std: float = 0.0
    values: tuple[float, ...] = ()

    def support(self) -> tuple[float, float]:
        """The smallest and largest value a draw can take."""
        if self.kind == "choice":
            return min(self.values), max(self.values)
        return self.lo, self.hi

    def extremes(self) -> tuple[float, ...]:
        """The values whose validity bounds every draw's (the ends, every choice; ±inf for
        a normal without bounds)."""
        if self.kind == "choice":
            return tuple(sorted(set(self.values)))
        return (self.lo,) if self.lo == self.hi else (self.lo, self.hi)

    def draw(self, u: float) -> float:
        """The value of the uniform number u in [0, 1) (inverse CDF)."""
        if self.kind == "uniform":
            return self.lo + u * (self.hi - self.lo)
        if self.kind == "log-uniform":
            return math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        if self.kind == "normal":
            nd = NormalDist(self.mean, self.std)
            a = nd.cdf(self.lo) if math.isfinite(self.lo) else 0.0
            b = nd.cdf(self.hi) if math.isfinite(self.hi) else 1.0
            p = min(max(a + u * (b - a), 1e-300), 1.0 - 1e-16)
            return min(max(nd.inv_cdf(p), self.lo), self.hi)
        return self.values[min(int(u * len(self.values)), len(self.values) - 1)]


def uniform_number(campaign_seed: int, sample: int, name: str) -> float:
    """u in [0, 1) of (campaign seed, sample, parameter) alone."""
    rng = np.random.default_rng([campaign_seed, sample, zlib.crc32(name.encode())])
    return float(rng.random())


def draw_sample(
    campaign_seed: int, sample: int, distributions: Mapping[str, Distribution]
) -> dict[str, float | int]:
    """Every parameter's value in sample ``sample``; ``seed`` is drawn even when the file
    does not list it (each sample flies its own sensor noise)."""
    out: dict[str, float | int] = {}
    for name in PARAMETER_NAMES:
        u = uniform_number(campaign_seed, sample, name)
        if name in distributions:
            value = distributions[name].draw(u)
            out[name] = int(round(value)) if _SPECS[name].integer else value
        elif name == "seed":
            out[name] = min(int(u * (SEED_MAX + 1)), SEED_MAX)
    return out


# -- applying a sample to the base mission -------------------------------------------------
def apply_parameters(
    base: Mapping[str, Any], values: Mapping[str, float | int], perturbation_t_s: float
) -> dict[str, Any]:
    """The base mission's tables (as ``tomllib`` reads them) with ``values`` applied; the
    events the values make are inserted at ``perturbation_t_s`` in time order."""
    from plant.model.params import SensorParams, VehicleParams

    doc = {k: (dict(v) if isinstance(v, dict) else list(v)) for k, v in base.items()}
    doc["mission"] = dict(doc.get("mission", {}))
    vehicle = doc["vehicle"] = dict(doc.get("vehicle", {}))
    sensors = doc["sensors"] = dict(doc.get("sensors", {}))
    t = perturbation_t_s
    events: list[dict[str, Any]] = []
    if "seed" in values:
        doc["mission"]["seed"] = int(values["seed"])
    for key in (*_VEHICLE_SCALARS, "motor_time_constant_s"):
        if key in values:
            vehicle[key] = float(values[key])
    if any(f"inertia_{a}_kg_m2" in values for a in _AXES):
        j = list(vehicle.get("inertia_kg_m2", VehicleParams.inertia_kg_m2))
        for i, a in enumerate(_AXES):
            j[i] = float(values.get(f"inertia_{a}_kg_m2", j[i]))
        vehicle["inertia_kg_m2"] = j
    for name, keys in _SENSOR_SCALES.items():
        if name in values:
            for key in keys:
                sensors[key] = float(values[name]) * float(
                    sensors.get(key, getattr(SensorParams, key))
                )
    mass = float(values.get("payload_mass_kg", 0.0))
    if mass > 0.0:
        pos = [float(values.get(f"payload_{a}_m", 0.0)) for a in _AXES]
        events.append({"t_s": t, "action": "attach_payload", "mass_kg": mass, "position_m": pos})
    torque = [float(values.get(f"disturbance_{a}_N_m", 0.0)) for a in _AXES]
    if any(torque):
        duration = float(doc["mission"].get("duration_s", 0.0)) - t
        events.append(
            {"t_s": t, "action": "disturbance", "torque_N_m": torque, "duration_s": duration}
        )
    for i in range(1, 5):
        key = f"motor_efficiency_{i}"
        if key in values and values[key] != 1.0:
            events.append(
                {"t_s": t, "action": "motor_efficiency", "motor": i, "factor": values[key]}
            )
    if events:
        old = list(doc.get("event", []))
        before = [e for e in old if e.get("t_s", 0.0) <= t]
        doc["event"] = before + events + [e for e in old if e.get("t_s", 0.0) > t]
    return doc

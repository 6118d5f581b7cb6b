"""Parameters of the true plant: the vehicle (paper §II, DESIGN §5) and its sensors.

Frozen dataclasses with SI units in the field names. ``from_mapping`` builds one from a
mission file table (``[vehicle]`` / ``[sensors]``), validating every key and value; every
error names the source, the key, the value and the allowed range. ``__post_init__`` applies
the same checks to values given in code.

Geometry profiles place the four rotors in body FRD and give each its reaction-moment sign
(paper eq. 13 and DESIGN §2):

* ``paper``: the motor order of the paper's matrix M (13): 1 rear-right, 2 front-right,
  3 rear-left, 4 front-left; reaction moments (+, −, −, +)·c_m·f_i about b_z.
* ``px4_quad_x``: PX4's quad-X order: 1 front-right, 2 rear-left, 3 front-left, 4 rear-right;
  motors 1 and 2 spin counter-clockwise seen from above, so their reaction moment is +b_z
  (yaw right): (+, +, −, −).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

Vec3 = tuple[float, float, float]

STANDARD_GRAVITY_M_S2 = 9.80665


class ParamError(ValueError):
    """A parameter value outside its allowed range, or an unknown key."""


class _Range(NamedTuple):
    lo: float
    hi: float
    lo_open: bool = False
    unit: str = ""

    def describe(self) -> str:
        left = "(" if self.lo_open else "["
        unit = f" {self.unit}" if self.unit else ""
        return f"{left}{self.lo!r}, {self.hi!r}]{unit}"

    def contains(self, v: float) -> bool:
        if self.lo_open:
            return self.lo < v <= self.hi
        return self.lo <= v <= self.hi


def _check_value(source: str, key: str, value: Any, rng: _Range, *, optional: bool) -> None:
    if value is None and optional:
        return
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParamError(
            f"{source}: {key} = {value!r}: expected a number in {rng.describe()}"
            + (" (or leave it out)" if optional else "")
        )
    if not math.isfinite(value) or not rng.contains(value):
        raise ParamError(f"{source}: {key} = {value!r} outside the allowed range {rng.describe()}")


def _check_vector(source: str, key: str, value: Any, rng: _Range, n: int = 3) -> None:
    if not isinstance(value, tuple | list) or len(value) != n:
        raise ParamError(
            f"{source}: {key} = {value!r}: expected a list of {n} numbers, each in "
            f"{rng.describe()}"
        )
    for i, v in enumerate(value):
        _check_value(source, f"{key}[{i}]", v, rng, optional=False)


def _validate(obj: Any, ranges: Mapping[str, _Range], source: str) -> None:
    for f in fields(obj):
        rng = ranges[f.name]
        value = getattr(obj, f.name)
        if f.type in ("Vec3", "tuple[float, float, float]"):
            _check_vector(source, f.name, value, rng)
            # lists from TOML become tuples so the dataclass stays hashable and immutable
            object.__setattr__(obj, f.name, tuple(float(v) for v in value))
        else:
            _check_value(source, f.name, value, rng, optional="None" in str(f.type))
            if str(f.type).startswith("float") and isinstance(value, int):
                object.__setattr__(obj, f.name, float(value))


# --------------------------------------------------------------------------------------------
# Vehicle
# --------------------------------------------------------------------------------------------
_VEHICLE_RANGES: dict[str, _Range] = {
    "mass_kg": _Range(0.05, 50.0, unit="kg"),
    "inertia_kg_m2": _Range(1e-6, 10.0, unit="kg m²"),
    "inertia_offdiag_kg_m2": _Range(-10.0, 10.0, unit="kg m²"),
    "rotor_offset_m": _Range(0.01, 2.0, unit="m"),
    "thrust_coefficient_N_s2_rad2": _Range(1e-9, 1e-2, unit="N/(rad/s)²"),
    "moment_coefficient_m": _Range(0.0, 1.0, unit="m"),
    "esc_gain_rad_s": _Range(1.0, 1e5, unit="rad/s"),
    "esc_offset_rad_s": _Range(0.0, 1e5, unit="rad/s"),
    "rotor_speed_min_rad_s": _Range(0.0, 1e5, unit="rad/s"),
    "rotor_speed_max_rad_s": _Range(1.0, 1e5, unit="rad/s"),
    "motor_time_constant_s": _Range(1e-4, 5.0, unit="s"),
    "motor_time_constant_up_s": _Range(1e-4, 5.0, unit="s"),
    "motor_time_constant_down_s": _Range(1e-4, 5.0, unit="s"),
    "gravity_m_s2": _Range(0.0, 30.0, unit="m/s²"),
    "collision_half_extents_m": _Range(0.005, 2.0, unit="m"),
}


@dataclass(frozen=True)
class VehicleParams:
    """The true quadrotor (DESIGN §5 defaults; paper §II).

    mass_kg : total mass m without payload; the body origin is its centre of mass.
    inertia_kg_m2 : diagonal (J_xx, J_yy, J_zz) of J about the centre of mass, body FRD.
    inertia_offdiag_kg_m2 : off-diagonal tensor entries (J_xy, J_xz, J_yz) [kg m²]
        (tensor entries, i.e. minus the products of inertia ∫xy dm).
    rotor_offset_m : l, the x and y offset of each rotor from the centre (arm / √2).
    thrust_coefficient_N_s2_rad2 : c_f in f_i = c_f ω_i² (12).
    moment_coefficient_m : c_m in τ_i = ±c_m f_i (13).
    esc_gain_rad_s, esc_offset_rad_s : c_u1, c_u0 of ω_tar = c_u1 u + c_u0 (§II-B).
    rotor_speed_min_rad_s, rotor_speed_max_rad_s : limits of ω_tar when armed.
    motor_time_constant_s : T_M of the first-order lag (11).
    motor_time_constant_up_s, motor_time_constant_down_s : optional separate constants for
        spin-up and spin-down (None: T_M for both).
    gravity_m_s2 : local gravity g.
    collision_half_extents_m : half sizes of the collision box (airframe and legs), FRD.
    """

    mass_kg: float = 0.80
    inertia_kg_m2: Vec3 = (6.5e-3, 6.5e-3, 1.2e-2)
    inertia_offdiag_kg_m2: Vec3 = (0.0, 0.0, 0.0)
    rotor_offset_m: float = 0.1237
    thrust_coefficient_N_s2_rad2: float = 5.57e-6
    moment_coefficient_m: float = 0.0244
    esc_gain_rad_s: float = 738.0
    esc_offset_rad_s: float = 100.0
    rotor_speed_min_rad_s: float = 100.0
    rotor_speed_max_rad_s: float = 838.0
    motor_time_constant_s: float = 0.05
    motor_time_constant_up_s: float | None = None
    motor_time_constant_down_s: float | None = None
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2
    collision_half_extents_m: Vec3 = (0.15, 0.15, 0.04)

    def __post_init__(self) -> None:
        self._check("VehicleParams")

    def _check(self, source: str) -> None:
        _validate(self, _VEHICLE_RANGES, source)
        if self.rotor_speed_min_rad_s >= self.rotor_speed_max_rad_s:
            raise ParamError(
                f"{source}: rotor_speed_min_rad_s = {self.rotor_speed_min_rad_s!r} must be "
                f"below rotor_speed_max_rad_s = {self.rotor_speed_max_rad_s!r}"
            )
        jx, jy, jz = self.inertia_kg_m2
        for name, a, b, c in (("J_xx", jx, jy, jz), ("J_yy", jy, jz, jx), ("J_zz", jz, jx, jy)):
            if a > b + c:
                raise ParamError(
                    f"{source}: inertia_kg_m2 = {list(self.inertia_kg_m2)!r}: {name} = {a!r} "
                    f"exceeds the sum of the other two ({b + c!r}); no rigid body has that "
                    "inertia (triangle inequality)"
                )
        if not _positive_definite(self.inertia_tensor_B()):
            raise ParamError(
                f"{source}: inertia_offdiag_kg_m2 = {list(self.inertia_offdiag_kg_m2)!r} "
                f"with inertia_kg_m2 = {list(self.inertia_kg_m2)!r}: the tensor is not "
                "positive definite"
            )
        hover = self.hover_rotor_speed_rad_s()
        if not self.rotor_speed_min_rad_s <= hover <= self.rotor_speed_max_rad_s:
            raise ParamError(
                f"{source}: the hover rotor speed sqrt(m g / (4 c_f)) = {hover:.1f} rad/s lies "
                f"outside [rotor_speed_min_rad_s, rotor_speed_max_rad_s] = "
                f"[{self.rotor_speed_min_rad_s!r}, {self.rotor_speed_max_rad_s!r}]: this "
                "vehicle cannot hover (check mass_kg and thrust_coefficient_N_s2_rad2)"
            )

    @classmethod
    def from_mapping(
        cls, mapping: Mapping[str, Any], source: str = "[vehicle]"
    ) -> VehicleParams:
        """Defaults overridden by a mission's ``[vehicle]`` table; errors name source and key."""
        return _from_mapping(cls, mapping, source)

    # -- derived quantities ------------------------------------------------------------------
    def inertia_tensor_B(self) -> tuple[Vec3, Vec3, Vec3]:
        """J about the centre of mass in body FRD, rows [kg m²]."""
        jx, jy, jz = self.inertia_kg_m2
        jxy, jxz, jyz = self.inertia_offdiag_kg_m2
        return ((jx, jxy, jxz), (jxy, jy, jyz), (jxz, jyz, jz))

    @property
    def time_constant_up_s(self) -> float:
        return self.motor_time_constant_up_s or self.motor_time_constant_s

    @property
    def time_constant_down_s(self) -> float:
        return self.motor_time_constant_down_s or self.motor_time_constant_s

    def hover_rotor_speed_rad_s(self, extra_mass_kg: float = 0.0) -> float:
        """ω_h = sqrt((m + extra) g / (4 c_f)): equal rotor speeds whose thrust is the weight."""
        m = self.mass_kg + extra_mass_kg
        return math.sqrt(m * self.gravity_m_s2 / (4.0 * self.thrust_coefficient_N_s2_rad2))

    def command_for_speed(self, omega_rad_s: float) -> float:
        """ESC input u that targets ω: u = (ω − c_u0) / c_u1 (inverse of the ESC map)."""
        return (omega_rad_s - self.esc_offset_rad_s) / self.esc_gain_rad_s

    def hover_command(self, extra_mass_kg: float = 0.0) -> float:
        """The ESC input u of hover (all four rotors equal)."""
        return self.command_for_speed(self.hover_rotor_speed_rad_s(extra_mass_kg))


def _from_mapping(cls: type, mapping: Mapping[str, Any], source: str) -> Any:
    """``cls`` (a params dataclass) from its defaults overridden by ``mapping``, checked once
    with ``source`` in its errors (``__post_init__`` would name the class instead)."""
    if not isinstance(mapping, Mapping):
        raise ParamError(f"{source}: expected a table of parameters, got {mapping!r}")
    names = [f.name for f in fields(cls)]
    for key in mapping:
        if key not in names:
            raise ParamError(
                f"{source}: {key} = {mapping[key]!r}: unknown key; allowed: {', '.join(names)}"
            )
    obj = object.__new__(cls)
    for f in fields(cls):
        object.__setattr__(obj, f.name, mapping.get(f.name, f.default))
    obj._check(source)
    return obj


def _positive_definite(m: tuple[Vec3, Vec3, Vec3]) -> bool:
    """Sylvester's criterion on a symmetric 3x3 matrix."""
    (a, b, c), (_, d, e), (_, _, f) = m
    m1 = a
    m2 = a * d - b * b
    m3 = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c)
    return m1 > 0.0 and m2 > 0.0 and m3 > 0.0


# --------------------------------------------------------------------------------------------
# Sensors
# --------------------------------------------------------------------------------------------
_SENSOR_RANGES: dict[str, _Range] = {
    "gyro_noise_density_rad_s_sqrtHz": _Range(0.0, 1.0, unit="rad/s/√Hz"),
    "gyro_bias_turn_on_rad_s": _Range(0.0, 1.0, unit="rad/s"),
    "gyro_bias_random_walk_rad_s2_sqrtHz": _Range(0.0, 1.0, unit="rad/s²/√Hz"),
    "gyro_range_rad_s": _Range(0.1, 1000.0, lo_open=True, unit="rad/s"),
    "accel_noise_density_m_s2_sqrtHz": _Range(0.0, 10.0, unit="m/s²/√Hz"),
    "accel_bias_turn_on_m_s2": _Range(0.0, 10.0, unit="m/s²"),
    "accel_bias_random_walk_m_s3_sqrtHz": _Range(0.0, 10.0, unit="m/s³/√Hz"),
    "accel_range_m_s2": _Range(10.0, 10000.0, unit="m/s²"),
    "baro_rate_hz": _Range(1.0, 1000.0, unit="Hz"),
    "baro_noise_Pa": _Range(0.0, 1000.0, unit="Pa"),
    "baro_drift_Pa_s": _Range(-100.0, 100.0, unit="Pa/s"),
    "mag_rate_hz": _Range(1.0, 1000.0, unit="Hz"),
    "mag_noise_density_gauss_sqrtHz": _Range(0.0, 1.0, unit="gauss/√Hz"),
    "mag_strength_gauss": _Range(0.0, 1.0, lo_open=True, unit="gauss"),
    "mag_declination_deg": _Range(-180.0, 180.0, unit="deg"),
    "mag_inclination_deg": _Range(-90.0, 90.0, unit="deg"),
    "gps_rate_hz": _Range(0.5, 100.0, unit="Hz"),
    "gps_horizontal_noise_m": _Range(0.0, 100.0, unit="m"),
    "gps_vertical_noise_m": _Range(0.0, 100.0, unit="m"),
    "gps_velocity_noise_m_s": _Range(0.0, 10.0, unit="m/s"),
    "gps_noise_time_s": _Range(0.0, 100.0, unit="s"),
    "gps_bias_horizontal_m": _Range(0.0, 100.0, unit="m"),
    "gps_bias_vertical_m": _Range(0.0, 100.0, unit="m"),
    "gps_bias_time_s": _Range(1.0, 1e6, unit="s"),
    "gps_satellites": _Range(0, 64),
    "home_lat_deg": _Range(-89.0, 89.0, unit="deg"),
    "home_lon_deg": _Range(-180.0, 180.0, unit="deg"),
    "home_alt_m": _Range(-500.0, 9000.0, unit="m"),
    "ground_truth_rate_hz": _Range(0.0, 10000.0, unit="Hz"),
}


@dataclass(frozen=True)
class SensorParams:
    """Sensor models (DESIGN §5; ``notes/control_plant.md`` §1.3). IMU every tick.

    White noise is given as a density N; the per-sample standard deviation is
    σ_d = N / sqrt(Δt) for a sensor sampled every Δt (the integrating-sampler form of
    Gazebo's IMU plugin). Bias random walk: b_{k+1} = b_k + N_b sqrt(Δt) n_k. Turn-on bias:
    one draw per axis and run, σ as given.

    gyro_* / accel_* : IMU, body FRD; ranges saturate like a ±2000 °/s, ±16 g part.
    baro_* : ISA static pressure of the altitude, white noise σ [Pa] at ``baro_rate_hz``,
        optional linear drift [Pa/s].
    mag_* : Earth field of the home location (strength, declination east of north,
        inclination down from horizontal), rotated into the body, at ``mag_rate_hz``.
    gps_* : NED position around the home, 10 Hz: receiver noise σ per fix low-pass filtered
        with ``gps_noise_time_s``, plus a bias wandering with stationary σ
        ``gps_bias_*_m`` and correlation time ``gps_bias_time_s`` (``plant.model.gps.Gps``);
        white velocity noise; ``home_*`` WGS-84 origin (PX4's default home in Zurich).
    ground_truth_rate_hz : default rate of HIL_STATE_QUATERNION (SET_MESSAGE_INTERVAL
        changes it at run time; 0 = never).
    """

    gyro_noise_density_rad_s_sqrtHz: float = 7e-5
    gyro_bias_turn_on_rad_s: float = 0.0087
    gyro_bias_random_walk_rad_s2_sqrtHz: float = 3.9e-5
    gyro_range_rad_s: float = math.radians(2000.0)
    accel_noise_density_m_s2_sqrtHz: float = 1e-3
    accel_bias_turn_on_m_s2: float = 0.05
    accel_bias_random_walk_m_s3_sqrtHz: float = 0.0
    accel_range_m_s2: float = 16.0 * STANDARD_GRAVITY_M_S2
    baro_rate_hz: float = 50.0
    baro_noise_Pa: float = 1.0
    baro_drift_Pa_s: float = 0.0
    mag_rate_hz: float = 100.0
    mag_noise_density_gauss_sqrtHz: float = 4e-4
    mag_strength_gauss: float = 0.4824
    mag_declination_deg: float = 3.406
    mag_inclination_deg: float = 63.157
    gps_rate_hz: float = 10.0
    gps_horizontal_noise_m: float = 0.03
    gps_vertical_noise_m: float = 0.05
    gps_velocity_noise_m_s: float = 0.05
    gps_noise_time_s: float = 0.4
    gps_bias_horizontal_m: float = 0.3
    gps_bias_vertical_m: float = 0.4
    gps_bias_time_s: float = 3600.0
    gps_satellites: int = 10
    home_lat_deg: float = 47.397742
    home_lon_deg: float = 8.545594
    home_alt_m: float = 488.0
    ground_truth_rate_hz: float = 200.0

    def __post_init__(self) -> None:
        self._check("SensorParams")

    def _check(self, source: str) -> None:
        sats = self.gps_satellites
        if not isinstance(sats, int) or isinstance(sats, bool):
            raise ParamError(
                f"{source}: gps_satellites = {sats!r}: expected a whole number in [0, 64]"
            )
        _validate(self, _SENSOR_RANGES, source)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], source: str = "[sensors]") -> SensorParams:
        """Defaults overridden by a mission's ``[sensors]`` table; errors name source and key."""
        return _from_mapping(cls, mapping, source)


# --------------------------------------------------------------------------------------------
# Geometry profiles
# --------------------------------------------------------------------------------------------
GEOMETRIES = ("paper", "px4_quad_x")


class GeometryProfile(NamedTuple):
    """Rotor layout in motor order 1..4.

    rotor_positions_B_m : (x, y, z) of each rotor hub from the body origin, FRD [m].
    moment_signs : s_i in τ_z,i = s_i c_m f_i (+1: reaction moment along +b_z, yaw right).
    """

    name: str
    rotor_positions_B_m: tuple[Vec3, Vec3, Vec3, Vec3]
    moment_signs: tuple[float, float, float, float]

    def allocation_matrix(self, moment_coefficient_m: float) -> tuple[tuple[float, ...], ...]:
        """Rows τ_x, τ_y, τ_z, F_z of M (13) for thrust along −b_z: τ_x = −y_i f_i,
        τ_y = x_i f_i, τ_z = s_i c_m f_i, F_z = Σ f_i (magnitude)."""
        pos = self.rotor_positions_B_m
        return (
            tuple(-p[1] for p in pos),
            tuple(p[0] for p in pos),
            tuple(s * moment_coefficient_m for s in self.moment_signs),
            (1.0, 1.0, 1.0, 1.0),
        )


def geometry_profile(name: str, rotor_offset_m: float) -> GeometryProfile:
    """The named rotor layout with lever arm l = ``rotor_offset_m``."""
    l = rotor_offset_m
    if name == "paper":
        # columns of M (13): (-l,-l,c), (-l,+l,-c), (+l,-l,-c), (+l,+l,+c) for (τx, τy, τz)
        # with τx = -y f, τy = x f: 1 (x=-l, y=+l) rear-right, 2 (+l, +l) front-right,
        # 3 (-l, -l) rear-left, 4 (+l, -l) front-left.
        return GeometryProfile(
            "paper",
            ((-l, l, 0.0), (l, l, 0.0), (-l, -l, 0.0), (l, -l, 0.0)),
            (1.0, -1.0, -1.0, 1.0),
        )
    if name == "px4_quad_x":
        return GeometryProfile(
            "px4_quad_x",
            ((l, l, 0.0), (-l, -l, 0.0), (l, -l, 0.0), (-l, l, 0.0)),
            (1.0, 1.0, -1.0, -1.0),
        )
    raise ParamError(f"geometry = {name!r}: unknown profile; allowed: {', '.join(GEOMETRIES)}")

"""Typed records of the HIL link: what the plant and the controller exchange.

These are the only shapes that cross the link layer. The codec (``hil_bridge.codec``) turns
them into MAVLink 2 frames of the common dialect and back. Frames and units are in the field
names: body frame FRD, inertial frame NED, quaternions Hamilton scalar-first ``(w, x, y, z)``
rotating body -> NED, SI units except where MAVLink fixes another (gauss, hPa).

Records on the 1 kHz path are ``NamedTuple``: immutable, typed, and about six times cheaper to
build than a frozen dataclass (0.3 µs against 1.7 µs, measured here), which matters at 1 kHz.
The hot path builds them with the factories of ``record_factory`` (``new_sensor_frame``,
...), half the cost again; that trick lives here only.
"""

from __future__ import annotations

from collections.abc import Callable
from types import MethodType
from typing import NamedTuple, TypeVar

R = TypeVar("R", bound=tuple)


def record_factory(cls: type[R]) -> Callable[[tuple], R]:
    """The factory ``f(fields) -> cls`` of a NamedTuple from one tuple of all its fields, in
    order: ``tuple.__new__`` bound to ``cls``, which skips the NamedTuple's Python-level
    ``__new__`` (defaults, keyword handling): about half the cost of ``cls(...)``, as cheap
    as ``tuple.__new__(cls, fields)`` written in place. The tuple's length is not checked
    here: tests/test_record_factories.py checks that every call site gives exactly the
    fields."""
    return MethodType(tuple.__new__, cls)

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

# HIL_SENSOR.fields_updated groups (PX4 SimulatorMavlink.hpp SensorSource; DESIGN §2).
FIELDS_ACCEL = 0b111
FIELDS_GYRO = 0b111000
FIELDS_MAG = 0b111000000
FIELDS_BARO = 0b1101000000000  # abs_pressure | pressure_alt | temperature
FIELDS_DIFF_PRESSURE = 0b10000000000
FIELDS_RESET = 1 << 31  # HIL_SENSOR_UPDATED_RESET
FIELDS_IMU = FIELDS_ACCEL | FIELDS_GYRO

MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MODE_FLAG_SAFETY_ARMED = 128
ACTUATOR_FLAG_LOCKSTEP = 1
N_CONTROLS = 16


class SensorFrame(NamedTuple):
    """One ``HIL_SENSOR`` (107) sample, simulator -> autopilot.

    t_us : simulation time [µs] since the start of the run, strictly increasing.
    accel_B_m_s2 : specific force in body FRD [m/s²] (at rest, level: (0, 0, -9.81)).
    gyro_B_rad_s : angular rate of body w.r.t. NED in body FRD [rad/s].
    mag_B_gauss : magnetic field in body FRD [gauss].
    abs_pressure_hPa, diff_pressure_hPa : static and differential pressure [hPa].
    pressure_alt_m : barometric altitude [m].
    temperature_degC : [°C].
    fields_updated : bit mask of the ``FIELDS_*`` groups that hold a new sample.
    sensor_id : sensor instance; only id 0 advances PX4's lockstep.
    """

    t_us: int
    accel_B_m_s2: Vec3
    gyro_B_rad_s: Vec3
    mag_B_gauss: Vec3
    abs_pressure_hPa: float
    diff_pressure_hPa: float
    pressure_alt_m: float
    temperature_degC: float
    fields_updated: int
    sensor_id: int = 0


class ActuatorFrame(NamedTuple):
    """One ``HIL_ACTUATOR_CONTROLS`` (93), autopilot -> simulator.

    t_us : ``time_usec`` of the sensor frame this answers [µs].
    controls : 16 channels; motors 0..3 are ESC commands u in [0, 1] (paper §II-B), in the
        motor order of the agreed geometry profile.
    mode : MAV_MODE flags; bit 128 (SAFETY_ARMED) set when armed.
    flags : bit 0 set when the sender runs lockstep.
    """

    t_us: int
    controls: tuple[float, ...]
    mode: int
    flags: int

    @property
    def armed(self) -> bool:
        return bool(self.mode & MODE_FLAG_SAFETY_ARMED)

    @property
    def lockstep(self) -> bool:
        return bool(self.flags & ACTUATOR_FLAG_LOCKSTEP)

    @property
    def motors(self) -> tuple[float, float, float, float]:
        c = self.controls
        return (c[0], c[1], c[2], c[3])


class GpsFrame(NamedTuple):
    """One ``HIL_GPS`` (113) fix, simulator -> autopilot.

    t_us : simulation time [µs] of the fix.
    lat_deg, lon_deg : WGS-84 [deg]; alt_m : altitude above MSL [m].
    eph_m, epv_m : horizontal and vertical dilution / accuracy [m].
    vel_N_m_s : velocity (north, east, down) [m/s]; ground_speed_m_s : |v_NE| [m/s].
    cog_deg : course over ground [deg, 0..360) or None when unknown.
    fix_type : 0..6 (3 = 3D fix); satellites_visible : count (255 unknown).
    gps_id : receiver instance; yaw_deg : heading from a dual antenna or None.
    """

    t_us: int
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_N_m_s: Vec3
    ground_speed_m_s: float
    cog_deg: float | None
    eph_m: float
    epv_m: float
    fix_type: int = 3
    satellites_visible: int = 10
    gps_id: int = 0
    yaw_deg: float | None = None


class GroundTruthFrame(NamedTuple):
    """One ``HIL_STATE_QUATERNION`` (115): the plant's true state, for logs and truth estimation.

    t_us : simulation time [µs].
    q_NB : attitude body -> NED, (w, x, y, z).
    omega_B_rad_s : body rates in FRD [rad/s].
    lat_deg, lon_deg, alt_m : position (MAVLink carries degE7 and mm).
    vel_N_m_s : velocity in NED [m/s] (MAVLink carries cm/s).
    accel_B_m_s2 : specific force in body FRD [m/s²] (MAVLink carries mG).
    ind_airspeed_m_s, true_airspeed_m_s : [m/s] (MAVLink carries cm/s).
    """

    t_us: int
    q_NB: Quat
    omega_B_rad_s: Vec3
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_N_m_s: Vec3
    accel_B_m_s2: Vec3
    ind_airspeed_m_s: float = 0.0
    true_airspeed_m_s: float = 0.0


# The hot path's factories of the link records (see ``record_factory``).
new_sensor_frame: Callable[[tuple], SensorFrame] = record_factory(SensorFrame)
new_actuator_frame: Callable[[tuple], ActuatorFrame] = record_factory(ActuatorFrame)
new_ground_truth_frame: Callable[[tuple], GroundTruthFrame] = record_factory(GroundTruthFrame)

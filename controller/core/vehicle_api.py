"""The contract between the vehicle's flight core and its ground link (MAVSDK, QGC, MAVProxy).

The flight core (the 1 kHz loop: estimator, generator, controller, sequencer) implements
``VehicleControl``; the ground link (``controller.vehicle.ground_link``) speaks MAVLink to ground
software and calls it. Neither knows the other's internals. All calls are made from the
vehicle process's one loop thread, between ticks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import NamedTuple, Protocol

from controller.law.events import ControllerEvent
from controller.law.param_table import ParamTable
from hil_bridge.records import GpsFrame

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

# PX4 custom_mode layout: custom_mode = (main << 16) | (sub << 24)  (notes/mavsdk.md).
PX4_MAIN_MANUAL = 1
PX4_MAIN_ALTCTL = 2
PX4_MAIN_POSCTL = 3
PX4_MAIN_AUTO = 4
PX4_MAIN_ACRO = 5
PX4_MAIN_OFFBOARD = 6
PX4_MAIN_STABILIZED = 7
PX4_MAIN_RATTITUDE = 8
PX4_SUB_AUTO_TAKEOFF = 2
PX4_SUB_AUTO_LOITER = 3
PX4_SUB_AUTO_MISSION = 4
PX4_SUB_AUTO_RTL = 5
PX4_SUB_AUTO_LAND = 6

# PX4's mode names as pymavlink (``mavutil.px4_map``), MAVProxy and PX4's console spell them.
PX4_MAIN_NAMES = {
    PX4_MAIN_MANUAL: "MANUAL", PX4_MAIN_ALTCTL: "ALTCTL", PX4_MAIN_POSCTL: "POSCTL",
    PX4_MAIN_AUTO: "AUTO", PX4_MAIN_ACRO: "ACRO", PX4_MAIN_OFFBOARD: "OFFBOARD",
    PX4_MAIN_STABILIZED: "STABILIZED", PX4_MAIN_RATTITUDE: "RATTITUDE",
}
PX4_AUTO_NAMES = {
    PX4_SUB_AUTO_TAKEOFF: "TAKEOFF", PX4_SUB_AUTO_LOITER: "LOITER",
    PX4_SUB_AUTO_MISSION: "MISSION", PX4_SUB_AUTO_RTL: "RTL", PX4_SUB_AUTO_LAND: "LAND",
}


class FlightMode(NamedTuple):
    """PX4 main/sub mode; ``custom_mode`` is what HEARTBEAT carries; ``str()`` is its PX4 name
    (``ALTCTL``, ``MISSION``, ...)."""

    main: int
    sub: int = 0

    @property
    def custom_mode(self) -> int:
        return (self.main << 16) | (self.sub << 24)

    @property
    def name(self) -> str:
        if self.main == PX4_MAIN_AUTO:
            return PX4_AUTO_NAMES.get(self.sub, f"AUTO.{self.sub}")
        return PX4_MAIN_NAMES.get(self.main, f"mode {self.main}.{self.sub}")

    def __str__(self) -> str:
        return self.name


MODE_STABILIZED = FlightMode(PX4_MAIN_STABILIZED)
MODE_MISSION = FlightMode(PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION)
MODE_HOLD = FlightMode(PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER)
MODE_OFFBOARD = FlightMode(PX4_MAIN_OFFBOARD)


class CommandResult(NamedTuple):
    """Outcome of a command: ``accepted`` and, when refused, why (for the log / STATUSTEXT)."""

    accepted: bool
    reason: str = ""


@dataclass(frozen=True)
class OffboardSetpoint:
    """An offboard set point from SET_ATTITUDE_TARGET.

    Either an attitude ``q_NB_sp`` (w, x, y, z) or body rates ``omega_B_sp_rad_s`` is given
    (the other is None); ``thrust`` is the normalized collective in [0, 1] (0.5 ~ hover is not
    assumed: the core maps it as documented in its height hold).
    """

    t_us: int
    q_NB_sp: Quat | None
    omega_B_sp_rad_s: Vec3 | None
    thrust: float


class BatteryReading(NamedTuple):
    """The battery as the vehicle last measured it (the plant's BATTERY_STATUS on the HIL
    link, like a power module): pack voltage [V], current [A], charge used [mAh], state of
    charge [0, 1], simulation time [µs] of the sample."""

    voltage_V: float
    current_A: float
    consumed_mAh: float
    remaining: float
    t_us: int


@dataclass(frozen=True)
class VehicleTelemetry:
    """A snapshot of the flight core for ground telemetry; SI units, FRD/NED.

    Fields that have no value yet (no sensor data) are None.
    """

    t_us: int  # simulation time of the last tick [µs] (0 before the first sensor frame)
    armed: bool
    mode: FlightMode
    hil_connected: bool
    q_NB: Quat | None  # estimated attitude
    omega_B_rad_s: Vec3 | None  # estimated body rates (bias-corrected)
    q_NB_cmd: Quat | None  # trajectory generator command q_c
    omega_B_cmd_rad_s: Vec3 | None  # ω_c in body FRD
    thrust_cmd: float  # normalized collective [0, 1]
    accel_B_m_s2: Vec3 | None  # last IMU sample
    gyro_B_rad_s: Vec3 | None
    mag_B_gauss: Vec3 | None
    abs_pressure_hPa: float | None
    temperature_degC: float | None
    pressure_alt_m: float | None
    height_m: float | None  # estimated height above the start point, positive up
    vz_up_m_s: float | None
    adaptive: bool
    theta_hat: Vec3
    lambda_hat: Vec3
    tau_d_hat: Vec3
    landed: bool
    mission_current: int  # index of the next mission item to run (== count when done)
    mission_count: int
    gps: GpsFrame | None = None  # the last HIL_GPS fix
    battery: BatteryReading | None = None  # the last battery measurement
    motor_u: tuple[float, float, float, float] | None = None  # ESC commands sent, [0, 1]
    mission_t_us: int | None = None  # mission time (since the flight started); None: not flying


class VehicleControl(Protocol):
    """What the ground link may ask of the flight core."""

    params: ParamTable

    def telemetry(self) -> VehicleTelemetry: ...

    def arm(self) -> CommandResult: ...

    def disarm(self) -> CommandResult: ...

    def set_adaptation(self, enabled: bool) -> CommandResult: ...

    def set_mode(self, mode: FlightMode) -> CommandResult: ...

    def set_offboard_setpoint(self, setpoint: OffboardSetpoint) -> None: ...

    def load_mission(self, events: Sequence[ControllerEvent]) -> CommandResult:
        """Replace the mission; item i of the upload is ``events[i]`` (ordered by t_us)."""
        ...

    def clear_mission(self) -> CommandResult: ...

    def mission_events(self) -> Sequence[ControllerEvent]:
        """The mission held now, wherever it came from (mission file or upload)."""
        ...

    def set_mission_current(self, seq: int) -> CommandResult:
        """Skip to item ``seq`` (events before it are not run)."""
        ...

    def pop_reached(self) -> list[int]:
        """Indices of mission items run since the last call (for MISSION_ITEM_REACHED)."""
        ...

    def params_changed(self) -> None:
        """The parameter table changed; rebuild gains before the next tick."""
        ...


@dataclass(slots=True)
class CoreCounters:
    """What the flight core counted (``firmware/law`` keeps the same ``fc_counters``).

    ticks : sensor frames stepped; bad_sensor_frames : frames with a non-finite accel or gyro
    value (the estimator skips them); truth_stale_ticks : ticks of the truth estimator flown
    on the filter because HIL_STATE_QUATERNION was older than flight_core.TRUTH_STALE_US;
    non_increasing_time : frames whose time_usec did not advance (refused with ValueError);
    refused_gains : parameter changes the peer laws refused (``gain_error`` says why).
    """

    ticks: int = 0
    bad_sensor_frames: int = 0
    truth_stale_ticks: int = 0
    non_increasing_time: int = 0
    refused_gains: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

"""The ``VehicleControl`` commands of the flight core (``controller.core.vehicle_api``): arm,
modes, offboard set points, the mission, adaptation; its telemetry for the ground link.

``VehicleCommands`` is a part of ``FlightCore`` (its base class): the commands read and set the
core's state and never run a tick. Pure: no I/O, no clock.
"""

from __future__ import annotations

from collections.abc import Sequence

from controller.core.vehicle_api import (
    MODE_HOLD,
    MODE_MISSION,
    MODE_OFFBOARD,
    MODE_STABILIZED,
    BatteryReading,
    CommandResult,
    FlightMode,
    OffboardSetpoint,
    VehicleTelemetry,
)
from controller.core.vehicle_log import VEHICLE_LOG_COLUMNS
from controller.law import quat
from controller.law.events import ControllerEvent

SUPPORTED_MODES = (MODE_STABILIZED, MODE_MISSION, MODE_HOLD, MODE_OFFBOARD)


class VehicleCommands:
    """The commands and telemetry of ``FlightCore`` (see the module docstring)."""

    _i_thrust = VEHICLE_LOG_COLUMNS.index("thrust_cmd_N")
    _i_u1 = VEHICLE_LOG_COLUMNS.index("u1")

    def arm(self) -> CommandResult:
        if self.armed:
            return CommandResult(True, "already armed")
        self.armed = True
        self._flying = False  # initialised on the next tick
        return CommandResult(True)

    def disarm(self) -> CommandResult:
        self.armed = False
        self._flying = False
        self.t_start_us = None
        return CommandResult(True)

    def set_adaptation(self, enabled: bool) -> CommandResult:
        if not self._augment:
            return CommandResult(False, f"law {self.setup.law!r} has no MRAC augmentation")
        self.params.set("ADAPTIVE", 1 if enabled else 0)
        self._params_version = self.params.version
        self.adaptive = bool(enabled)
        return CommandResult(True)

    def set_mode(self, mode: FlightMode) -> CommandResult:
        if mode not in SUPPORTED_MODES:
            names = ", ".join(str(m) for m in SUPPORTED_MODES)
            return CommandResult(False, f"mode {mode} not supported (this vehicle flies {names};"
                                 " it has no position controller)")
        if mode == MODE_OFFBOARD and self._offboard is None:
            return CommandResult(False, "offboard needs a set point first (SET_ATTITUDE_TARGET)")
        if mode != self.mode and self._flying:
            self._hold_here()
        self.mode = mode
        return CommandResult(True)

    def set_offboard_setpoint(self, setpoint: OffboardSetpoint) -> None:
        if setpoint.q_NB_sp is None and setpoint.omega_B_sp_rad_s is None:
            raise ValueError("offboard set point without attitude and without rates")
        self._offboard = setpoint

    def load_mission(self, events: Sequence[ControllerEvent]) -> CommandResult:
        try:
            self.sequencer.load(events)
        except ValueError as exc:
            return CommandResult(False, str(exc))
        return CommandResult(True)

    def clear_mission(self) -> CommandResult:
        self.sequencer.clear()
        return CommandResult(True)

    def mission_events(self) -> tuple[ControllerEvent, ...]:
        return self.sequencer.items

    def set_mission_current(self, seq: int) -> CommandResult:
        try:
            self.sequencer.set_current(seq)
        except ValueError as exc:
            return CommandResult(False, str(exc))
        return CommandResult(True)

    def pop_reached(self) -> list[int]:
        return self.sequencer.pop_reached()

    def _omega_cmd_B(self) -> quat.Vec3:
        """The command rate ω_c of the last tick in body components (telemetry)."""
        cmd_q, cmd_w, q = self._cmd_last
        return quat.rotate_inv(quat.mul(quat.conj(cmd_q), q), cmd_w)

    def telemetry(self) -> VehicleTelemetry:
        s = self.last_sensor
        est = self.estimator
        have = self._have_sensor and est.ready
        mr = self.mrac
        zero = (0.0, 0.0, 0.0)
        f_cmd = self._log[self._i_thrust] if self._flying else 0.0
        h = self._h_est
        return VehicleTelemetry(
            t_us=self.t_us,
            armed=self.armed,
            mode=self.mode,
            hil_connected=self._have_sensor,
            q_NB=self._q_est if have else None,
            omega_B_rad_s=self._w_est if have else None,
            q_NB_cmd=self._cmd_last[0] if self._flying else None,  # this tick's q_c
            omega_B_cmd_rad_s=self._omega_cmd_B() if self._flying else None,
            thrust_cmd=f_cmd / self._f_total_max,
            accel_B_m_s2=s.accel_B_m_s2 if s is not None else None,
            gyro_B_rad_s=s.gyro_B_rad_s if s is not None else None,
            mag_B_gauss=s.mag_B_gauss if s is not None else None,
            abs_pressure_hPa=s.abs_pressure_hPa if s is not None else None,
            temperature_degC=s.temperature_degC if s is not None else None,
            pressure_alt_m=s.pressure_alt_m if s is not None else None,
            height_m=h,
            vz_up_m_s=self._vz_est if h is not None else None,
            adaptive=self.adaptive,
            theta_hat=tuple(mr.theta_hat) if mr else zero,
            lambda_hat=mr.lambda_hat if mr else self._lambda_D,
            tau_d_hat=tuple(mr.tau_d_hat) if mr else zero,
            landed=not self._flying or (h is not None and h < 0.1),
            mission_current=self.sequencer.current,
            mission_count=len(self.sequencer.items),
            mission_t_us=None if self.t_start_us is None else self.t_us - self.t_start_us,
            gps=self.last_gps,
            battery=self.battery,
            motor_u=self._log[self._i_u1:self._i_u1 + 4] if self._flying else (0.0,) * 4,
        )

    def set_gps(self, gps) -> None:
        """The latest HIL_GPS fix, for the estimator's acceleration compensation (and the
        ground link's position telemetry)."""
        self.last_gps = gps
        self.estimator.gps(gps)

    def set_battery(self, reading: BatteryReading) -> None:
        """The latest battery measurement (ground telemetry only: the law does not use it)."""
        self.battery = reading

    def _hold_here(self) -> None:
        """Hold the current command attitude (level, current heading) and height."""
        yaw = quat.to_euler_zyx(self.generator.q_c)[2]
        self.sequencer.hold(0.0, 0.0, yaw, self._h_est)

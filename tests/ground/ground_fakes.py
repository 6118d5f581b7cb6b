"""A stand-in flight core for the ground-link tests: ``VehicleControl`` with simple dynamics.

The attitude follows the offboard set point with a first-order response (time constant
``tau_s``: slerp by 1 - exp(-dt/τ) per step towards an attitude set point, integration of
q̇ = ½ q ⊗ (0, ω) for a rate set point); the mission sequencer runs item i on the first step
whose mission time (since arming) reaches its ``t_us`` while in MISSION mode and armed.
Every call from the ground link is recorded in ``calls`` for the tests to check.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from controller.core.vehicle_api import (
    MODE_HOLD,
    MODE_MISSION,
    MODE_OFFBOARD,
    MODE_STABILIZED,
    CommandResult,
    FlightMode,
    OffboardSetpoint,
    Quat,
    VehicleTelemetry,
)
from controller.law.events import AdaptationSwitch, ControllerEvent
from controller.law.param_table import ParamSpec, ParamTable
from controller.law.quat import from_euler_zyx as quat_from_euler  # noqa: F401 (the tests' import)
from controller.law.quat import mul, normalize

SPECS = (
    ParamSpec("ATT_P_ROLL", 6.5, 0.0, 40.0, "1/s", "roll attitude gain"),
    ParamSpec("RATE_P_ROLL", 0.15, 0.0, 2.0, "N m s/rad", "roll rate gain"),
    ParamSpec("MRAC_GAMMA", 0.5, 0.0, 100.0, "1", "adaptation gain"),
    ParamSpec("MRAC_ON", 0, 0, 1, "bool", "adaptation switch", kind="int"),
    ParamSpec("PULSE_COUNT", 4, 1, 4001, "1", "pulses per train", kind="int"),
    ParamSpec("HOVER_THRUST", 0.5, 0.1, 0.9, "1", "hover collective"),
)
SUPPORTED_MODES = (MODE_STABILIZED, MODE_MISSION, MODE_HOLD, MODE_OFFBOARD)


def slerp(a: Quat, b: Quat, s: float) -> Quat:
    dot = sum(x * y for x, y in zip(a, b))
    if dot < 0.0:
        b, dot = tuple(-c for c in b), -dot
    if dot > 0.9995:
        return normalize(tuple(x + s * (y - x) for x, y in zip(a, b)))
    theta = math.acos(dot)
    sa, sb = math.sin((1 - s) * theta), math.sin(s * theta)
    st = math.sin(theta)
    return normalize(tuple((sa * x + sb * y) / st for x, y in zip(a, b)))


class FakeVehicle:
    """VehicleControl with first-order attitude dynamics and a mission sequencer."""

    def __init__(self, *, tau_s: float = 0.1, sensors: bool = True) -> None:
        self.params = ParamTable(SPECS)
        self.tau_s = tau_s
        self.sensors = sensors  # False: no sensor data yet (SYS_STATUS shows none)
        self.calls: list[tuple[str, object]] = []
        self.t_us = 0
        self.armed = False
        self.mode: FlightMode = MODE_STABILIZED
        self.adaptive = False
        self.q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.omega = (0.0, 0.0, 0.0)
        self.setpoint: OffboardSetpoint | None = None
        self.setpoints: list[OffboardSetpoint] = []
        self.events: list[ControllerEvent] = []
        self.mission_current = 0
        self.reached: list[int] = []
        self.t_armed_us: int | None = None
        self.refuse: dict[str, str] = {}  # call name -> reason to refuse it
        self.gps = None  # a hil_bridge.records.GpsFrame the tests set
        self.battery = None  # a vehicle_api.BatteryReading the tests set
        self.height_m = 1.5

    # --- simulation -------------------------------------------------------------------
    def step(self, dt_s: float) -> None:
        self.t_us += round(dt_s * 1e6)
        sp = self.setpoint if self.mode == MODE_OFFBOARD else None
        if sp is not None and sp.q_NB_sp is not None:
            q_new = slerp(self.q, sp.q_NB_sp, 1.0 - math.exp(-dt_s / self.tau_s))
            dq = mul((self.q[0], -self.q[1], -self.q[2], -self.q[3]), q_new)
            self.omega = tuple(2.0 * c / dt_s for c in dq[1:])
            self.q = q_new
        elif sp is not None and sp.omega_B_sp_rad_s is not None:
            a = 1.0 - math.exp(-dt_s / self.tau_s)
            self.omega = tuple(w + a * (ws - w) for w, ws in zip(self.omega, sp.omega_B_sp_rad_s))
            dq = mul(self.q, (0.0, *self.omega))
            self.q = normalize(tuple(c + 0.5 * dt_s * d for c, d in zip(self.q, dq)))
        else:
            self.omega = (0.0, 0.0, 0.0)
        if self.armed and self.mode == MODE_MISSION and self.t_armed_us is not None:
            mission_t = self.t_us - self.t_armed_us
            while (
                self.mission_current < len(self.events)
                and self.events[self.mission_current].t_us <= mission_t
            ):
                event = self.events[self.mission_current]
                if isinstance(event, AdaptationSwitch):
                    self.adaptive = event.enabled
                self.reached.append(self.mission_current)
                self.mission_current += 1

    # --- VehicleControl ---------------------------------------------------------------
    def _refused(self, name: str, arg: object = None) -> CommandResult | None:
        self.calls.append((name, arg))
        if name in self.refuse:
            return CommandResult(False, self.refuse[name])
        return None

    def telemetry(self) -> VehicleTelemetry:
        s = self.sensors
        return VehicleTelemetry(
            t_us=self.t_us,
            armed=self.armed,
            mode=self.mode,
            hil_connected=s,
            q_NB=self.q if s else None,
            omega_B_rad_s=self.omega if s else None,
            q_NB_cmd=(self.setpoint.q_NB_sp if self.setpoint and self.setpoint.q_NB_sp else self.q)
            if s
            else None,
            omega_B_cmd_rad_s=self.omega if s else None,
            thrust_cmd=self.setpoint.thrust if self.setpoint else 0.5,
            accel_B_m_s2=(0.0, 0.0, -9.81) if s else None,
            gyro_B_rad_s=self.omega if s else None,
            mag_B_gauss=(0.21, 0.0, 0.43) if s else None,
            abs_pressure_hPa=1013.25 if s else None,
            temperature_degC=15.0 if s else None,
            pressure_alt_m=0.0 if s else None,
            height_m=self.height_m if s else None,
            vz_up_m_s=0.0 if s else None,
            adaptive=self.adaptive,
            theta_hat=(0.1, 0.2, 0.3),
            lambda_hat=(1.0, 1.1, 1.2),
            tau_d_hat=(-0.01, 0.02, -0.03),
            landed=not self.armed,
            mission_current=self.mission_current,
            mission_count=len(self.events),
            mission_t_us=self.t_us - self.t_armed_us
            if self.armed and self.t_armed_us is not None else None,
            gps=self.gps,
            battery=self.battery,
            motor_u=(0.5, 0.5, 0.5, 0.5) if self.armed else (0.0, 0.0, 0.0, 0.0),
        )

    def arm(self) -> CommandResult:
        refused = self._refused("arm")
        if refused:
            return refused
        if not self.armed:
            self.armed = True
            self.t_armed_us = self.t_us
        return CommandResult(True)

    def disarm(self) -> CommandResult:
        refused = self._refused("disarm")
        if refused:
            return refused
        self.armed = False
        return CommandResult(True)

    def set_adaptation(self, enabled: bool) -> CommandResult:
        refused = self._refused("set_adaptation", enabled)
        if refused:
            return refused
        self.adaptive = enabled
        return CommandResult(True)

    def set_mode(self, mode: FlightMode) -> CommandResult:
        refused = self._refused("set_mode", mode)
        if refused:
            return refused
        if mode not in SUPPORTED_MODES:
            return CommandResult(False, f"mode {mode} not supported")
        self.mode = mode
        return CommandResult(True)

    def set_offboard_setpoint(self, setpoint: OffboardSetpoint) -> None:
        self.setpoint = setpoint
        self.setpoints.append(setpoint)

    def load_mission(self, events: Sequence[ControllerEvent]) -> CommandResult:
        refused = self._refused("load_mission", list(events))
        if refused:
            return refused
        self.events = list(events)
        self.mission_current = 0
        return CommandResult(True)

    def mission_events(self) -> list[ControllerEvent]:
        return list(self.events)

    def clear_mission(self) -> CommandResult:
        refused = self._refused("clear_mission")
        if refused:
            return refused
        self.events = []
        self.mission_current = 0
        return CommandResult(True)

    def set_mission_current(self, seq: int) -> CommandResult:
        refused = self._refused("set_mission_current", seq)
        if refused:
            return refused
        self.mission_current = seq
        return CommandResult(True)

    def pop_reached(self) -> list[int]:
        out, self.reached = self.reached, []
        return out

    def params_changed(self) -> None:
        self.calls.append(("params_changed", self.params.version))

    def count(self, name: str) -> int:
        return sum(1 for call, _ in self.calls if call == name)

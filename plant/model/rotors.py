"""Rotors, ESCs and motor lag (paper §II-B, eqs. 11-13).

Per rotor i (motor order of the geometry profile):

* ESC map: ω_tar = c_u1 u_i + c_u0 for the command u_i in [0, 1] when armed, limited to
  [ω_min, ω_max]; disarmed (MAV_MODE_FLAG_SAFETY_ARMED clear): ω_tar = 0, the rotor spins
  down.
* Motor lag (11): first order, ω̇ = (ω_tar − ω)/T_M, discretised exactly for a command held
  over the step: ω ← ω + (1 − e^{−Δt/T})(ω_tar − ω), with T = T_up when ω_tar > ω and
  T_down otherwise (the paper's T_M(sign ω̇) option; both equal T_M by default).
* Thrust (12): f_i = η_i c_f ω_i² along −b_z at the rotor position r_i (FRD), η_i the
  motor efficiency factor (1 when healthy).
* Reaction moment (13): τ_z,i = s_i c_m f_i about b_z, s_i = ±1 from the profile.

The torque is taken about the current centre of mass c (payload events move it):
τ = Σ (r_i − c) × (0, 0, −f_i) + (0, 0, Σ s_i c_m f_i), i.e. τ_x = −Σ (y_i − c_y) f_i and
τ_y = Σ (x_i − c_x) f_i; with c = 0 this is exactly M (13).

Pure and plain-float: it runs every physics sub-step.
"""

from __future__ import annotations

import math

from plant.model.params import GeometryProfile, VehicleParams


class Rotors:
    """State and model of the four rotors.

    vehicle : parameters (c_f, c_m, ESC map, limits, time constants).
    geometry : rotor layout in motor order.
    dt_s : the step of ``step`` [s] (one physics sub-step).
    """

    def __init__(self, vehicle: VehicleParams, geometry: GeometryProfile, dt_s: float):
        if not dt_s > 0.0:
            raise ValueError(f"rotor step dt_s = {dt_s!r} must be > 0")
        self.vehicle = vehicle
        self.geometry = geometry
        self.dt_s = dt_s
        self._cf = vehicle.thrust_coefficient_N_s2_rad2
        self._cm = vehicle.moment_coefficient_m
        self._cu1 = vehicle.esc_gain_rad_s
        self._cu0 = vehicle.esc_offset_rad_s
        self._wmin = vehicle.rotor_speed_min_rad_s
        self._wmax = vehicle.rotor_speed_max_rad_s
        self._a_up = -math.expm1(-dt_s / vehicle.time_constant_up_s)
        self._a_down = -math.expm1(-dt_s / vehicle.time_constant_down_s)
        self._x = tuple(p[0] for p in geometry.rotor_positions_B_m)
        self._y = tuple(p[1] for p in geometry.rotor_positions_B_m)
        self._s = geometry.moment_signs
        self.speeds_rad_s = [0.0, 0.0, 0.0, 0.0]
        self.targets_rad_s = [0.0, 0.0, 0.0, 0.0]
        self.efficiency = [1.0, 1.0, 1.0, 1.0]
        self.commands = [0.0, 0.0, 0.0, 0.0]
        self.invalid_commands = 0

    # -- command ---------------------------------------------------------------------------
    def command(self, u: tuple[float, ...], armed: bool) -> None:
        """Set the ESC targets from the commands u_1..u_4 (one actuator frame).

        Commands are clipped to [0, 1]; a non-finite command is counted in
        ``invalid_commands`` and that motor keeps its previous command.
        """
        t = self.targets_rad_s
        cmd = self.commands
        if not armed:
            cmd[0] = cmd[1] = cmd[2] = cmd[3] = 0.0
            t[0] = t[1] = t[2] = t[3] = 0.0
            return
        u0, u1, u2, u3 = u[0], u[1], u[2], u[3]
        s = u0 + u1 + u2 + u3
        if s - s != 0.0:  # a NaN or infinite command (or a sum that overflowed)
            self._command_checked(u)
            return
        u0 = 0.0 if u0 < 0.0 else 1.0 if u0 > 1.0 else u0
        u1 = 0.0 if u1 < 0.0 else 1.0 if u1 > 1.0 else u1
        u2 = 0.0 if u2 < 0.0 else 1.0 if u2 > 1.0 else u2
        u3 = 0.0 if u3 < 0.0 else 1.0 if u3 > 1.0 else u3
        cmd[0], cmd[1], cmd[2], cmd[3] = u0, u1, u2, u3
        cu1, cu0, lo, hi = self._cu1, self._cu0, self._wmin, self._wmax
        w = cu1 * u0 + cu0
        t[0] = lo if w < lo else (hi if w > hi else w)
        w = cu1 * u1 + cu0
        t[1] = lo if w < lo else (hi if w > hi else w)
        w = cu1 * u2 + cu0
        t[2] = lo if w < lo else (hi if w > hi else w)
        w = cu1 * u3 + cu0
        t[3] = lo if w < lo else (hi if w > hi else w)

    def _command_checked(self, u: tuple[float, ...]) -> None:
        """``command`` motor by motor, for a frame with a non-finite command."""
        t = self.targets_rad_s
        cmd = self.commands
        cu1, cu0, lo, hi = self._cu1, self._cu0, self._wmin, self._wmax
        for i in range(4):
            ui = u[i]
            if ui != ui or ui in (math.inf, -math.inf):
                self.invalid_commands += 1
                ui = cmd[i]
            elif ui < 0.0:
                ui = 0.0
            elif ui > 1.0:
                ui = 1.0
            cmd[i] = ui
            w = cu1 * ui + cu0
            t[i] = lo if w < lo else (hi if w > hi else w)

    def stop(self) -> None:
        """Targets to zero (disarmed or link lost): the rotors spin down with T_down."""
        self.command((0.0, 0.0, 0.0, 0.0), armed=False)

    def set_speeds(self, speeds_rad_s: tuple[float, float, float, float]) -> None:
        """Set rotor speeds and targets (trim at a hover start)."""
        self.speeds_rad_s[:] = speeds_rad_s
        self.targets_rad_s[:] = speeds_rad_s

    def set_efficiency(self, motor: int, factor: float) -> None:
        """Motor efficiency η (1-based motor of the profile): thrust and moment scale by η."""
        if motor not in (1, 2, 3, 4):
            raise ValueError(f"motor = {motor!r}: allowed 1..4 (profile order)")
        if not 0.0 <= factor <= 2.0:
            raise ValueError(f"motor efficiency factor = {factor!r} outside [0, 2]")
        self.efficiency[motor - 1] = float(factor)

    # -- dynamics --------------------------------------------------------------------------
    def step(self) -> None:
        """Advance the rotor speeds by one ``dt_s`` toward their targets (exact first order)."""
        w = self.speeds_rad_s
        t = self.targets_rad_s
        a_up, a_down = self._a_up, self._a_down
        d = t[0] - w[0]
        w[0] += (a_up if d > 0.0 else a_down) * d
        d = t[1] - w[1]
        w[1] += (a_up if d > 0.0 else a_down) * d
        d = t[2] - w[2]
        w[2] += (a_up if d > 0.0 else a_down) * d
        d = t[3] - w[3]
        w[3] += (a_up if d > 0.0 else a_down) * d

    def thrusts_N(self) -> tuple[float, float, float, float]:
        """f_i = η_i c_f ω_i² [N]."""
        cf = self._cf
        w = self.speeds_rad_s
        e = self.efficiency
        return (
            e[0] * cf * w[0] * w[0],
            e[1] * cf * w[1] * w[1],
            e[2] * cf * w[2] * w[2],
            e[3] * cf * w[3] * w[3],
        )

    def wrench_B(self, com_x_m: float = 0.0, com_y_m: float = 0.0) -> tuple[float, ...]:
        """(F, τ_x, τ_y, τ_z): total thrust F [N] (acting along −b_z) and the torque about the
        centre of mass at (com_x, com_y) in FRD [N m]."""
        cf = self._cf  # the thrusts of thrusts_N, written out (every physics step)
        w = self.speeds_rad_s
        e = self.efficiency
        f0 = e[0] * cf * w[0] * w[0]
        f1 = e[1] * cf * w[1] * w[1]
        f2 = e[2] * cf * w[2] * w[2]
        f3 = e[3] * cf * w[3] * w[3]
        x, y, s = self._x, self._y, self._s
        total = f0 + f1 + f2 + f3
        tx = -(y[0] * f0 + y[1] * f1 + y[2] * f2 + y[3] * f3) + com_y_m * total
        ty = (x[0] * f0 + x[1] * f1 + x[2] * f2 + x[3] * f3) - com_x_m * total
        tz = self._cm * (s[0] * f0 + s[1] * f1 + s[2] * f2 + s[3] * f3)
        return (total, tx, ty, tz)

"""A LiPo pack: charge, open-circuit voltage, internal resistance, sag under the rotors' current.

Pure: no I/O, no clock. The simulator samples it at ``BatteryParams.rate_hz`` of simulation
time with the rotors' speeds; between samples the current is held (a rectangle rule, exact
enough at 10 Hz for a pack that lasts minutes).

Electric current from the rotors: each rotor turns against its drag torque τ_i = c_m c_f ω_i²
(paper (12), (13): τ_i = c_m f_i), so it takes the shaft power τ_i ω_i = c_m c_f ω_i³; the
motors and ESCs pass ``efficiency`` of the electric power to the shaft, so

    I = (Σ c_m c_f ω_i³ / efficiency) / V + I_avionics,

with V the terminal voltage, which itself depends on I: V = V_oc(soc) − R I. The pair is
solved in closed form (the positive root of R I² − V_oc I + P = 0).

The battery does not feed back into thrust: the plant's ESC map ω_tar = c_u1 u + c_u0
(paper §II-B) is voltage-independent, as the paper's identification assumes. The vehicle
learns the battery state as a power module would tell it: the plant sends BATTERY_STATUS on
the HIL link (``plant.process.simulator_link``) and the vehicle reports it to ground stations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from plant.model.params import ParamError, _Range, _validate

# Open-circuit voltage of one LiPo cell against state of charge (0 .. 1), piecewise linear
# through typical discharge-curve points (4.20 V full, a plateau near 3.7 V, 3.30 V empty).
_SOC = (0.0, 0.05, 0.10, 0.20, 0.40, 0.60, 0.80, 0.95, 1.0)
_CELL_V = (3.30, 3.50, 3.61, 3.69, 3.77, 3.84, 3.97, 4.12, 4.20)


def cell_ocv_V(soc: float) -> float:
    """Open-circuit voltage of one cell [V] at state of charge ``soc`` (clamped to [0, 1])."""
    soc = min(1.0, max(0.0, soc))
    for i in range(1, len(_SOC)):
        if soc <= _SOC[i]:
            s0, s1 = _SOC[i - 1], _SOC[i]
            v0, v1 = _CELL_V[i - 1], _CELL_V[i]
            return v0 + (v1 - v0) * (soc - s0) / (s1 - s0)
    return _CELL_V[-1]


@dataclass(frozen=True)
class BatteryParams:
    """A pack (defaults: 3S 2200 mAh LiPo, the size a 0.8 kg quadrotor carries).

    cells : cells in series; capacity_mAh : rated charge; internal_resistance_ohm : the pack's
    series resistance (sag V = R I); efficiency : shaft power / electric power of motors and
    ESCs; avionics_current_A : the rest of the vehicle; initial_soc : charge at start [0, 1];
    rate_hz : how often the simulator samples it (and sends BATTERY_STATUS).
    """

    cells: int = 3
    capacity_mAh: float = 2200.0
    internal_resistance_ohm: float = 0.03
    efficiency: float = 0.7
    avionics_current_A: float = 0.5
    initial_soc: float = 1.0
    rate_hz: float = 10.0

    def __post_init__(self) -> None:
        if isinstance(self.cells, bool) or not isinstance(self.cells, int):
            raise ParamError(f"BatteryParams: cells = {self.cells!r} must be a whole number")
        _validate(self, _RANGES, "BatteryParams")


_RANGES = {
    "cells": _Range(1, 14),
    "capacity_mAh": _Range(1.0, 1e6, unit="mAh"),
    "internal_resistance_ohm": _Range(0.0, 10.0, unit="ohm"),
    "efficiency": _Range(0.05, 1.0),
    "avionics_current_A": _Range(0.0, 100.0, unit="A"),
    "initial_soc": _Range(0.0, 1.0),
    "rate_hz": _Range(0.1, 1000.0, unit="Hz"),
}


class BatteryState(NamedTuple):
    """One sample: terminal voltage [V], current [A], charge used [mAh], state of charge."""

    voltage_V: float
    current_A: float
    consumed_mAh: float
    soc: float


class Battery:
    """The pack's charge, integrated over the samples (see the module docstring)."""

    def __init__(self, params: BatteryParams, moment_coefficient_m: float,
                 thrust_coefficient_N_s2_rad2: float) -> None:
        self.params = params
        self._k_power = moment_coefficient_m * thrust_coefficient_N_s2_rad2 / params.efficiency
        self._consumed_As = 0.0
        self._capacity_As = params.capacity_mAh * 3.6
        self.state = self._solve(0.0)

    @property
    def soc(self) -> float:
        return max(0.0, self.params.initial_soc - self._consumed_As / self._capacity_As)

    def electric_power_W(self, rotor_speeds_rad_s) -> float:
        """Electric power the motors draw at these rotor speeds [W]."""
        return self._k_power * sum(abs(w) ** 3 for w in rotor_speeds_rad_s)

    def _solve(self, power_W: float) -> BatteryState:
        p = self.params
        v_oc = p.cells * cell_ocv_V(self.soc)
        r = p.internal_resistance_ohm
        power_W += p.avionics_current_A * v_oc  # avionics counted at the open-circuit voltage
        if r > 0.0:
            disc = v_oc * v_oc - 4.0 * r * power_W
            if disc < 0.0:  # more power than the pack can deliver: the maximum-power point
                current = v_oc / (2.0 * r)
            else:
                current = (v_oc - math.sqrt(disc)) / (2.0 * r)
        else:
            current = power_W / v_oc if v_oc > 0.0 else 0.0
        return BatteryState(v_oc - r * current, current, self._consumed_As / 3.6, self.soc)

    def step(self, rotor_speeds_rad_s, dt_s: float) -> BatteryState:
        """Draw the current of the last sample for ``dt_s`` [s], then sample again with these
        rotor speeds [rad/s]; returns the new sample."""
        self._consumed_As += self.state.current_A * dt_s
        self.state = self._solve(self.electric_power_W(rotor_speeds_rad_s))
        return self.state

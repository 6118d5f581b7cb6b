"""Helpers of the plant tests: actuator frames and open-loop flights built in code."""

from __future__ import annotations

from hil_bridge.records import ActuatorFrame
from plant.physics.simulator import Simulator

ARMED = 129  # MAV_MODE_FLAG_SAFETY_ARMED | CUSTOM_MODE_ENABLED, as PX4 sends it
DISARMED = 1


def actuator(t_us: int, u: tuple[float, float, float, float], armed: bool = True
             ) -> ActuatorFrame:
    """The HIL_ACTUATOR_CONTROLS answering the sensor frame of ``t_us``."""
    return ActuatorFrame(t_us, (*u, *(0.0,) * 12), ARMED if armed else DISARMED, 1)


def fly(sim: Simulator, u: tuple[float, float, float, float], ticks: int,
        armed: bool = True) -> list[tuple]:
    """Answer ``ticks`` ticks with the same command; the truth rows of those ticks."""
    rows = []
    for _ in range(ticks):
        sim.advance(actuator(sim.t_us, u, armed))
        rows.append(sim.truth_row())
    return rows

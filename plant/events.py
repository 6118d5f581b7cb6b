"""Plant events of a mission: executed by the plant at an exact tick.

``t_us`` is mission time: microseconds since the flight start (the tick of the first armed
actuator frame). Vectors are in body FRD, positions from the body origin (the unloaded centre
of mass) [m].
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class AttachPayload:
    """Attach a point mass rigidly at a body position (mass, CoM and inertia change)."""

    t_us: int
    mass_kg: float
    position_B_m: Vec3


@dataclass(frozen=True)
class DetachPayload:
    """Drop the payload attached last (the vehicle's own mass properties return)."""

    t_us: int


@dataclass(frozen=True)
class Disturbance:
    """A body-fixed external torque (and optional force at the CoM) for ``duration_us``."""

    t_us: int
    torque_B_N_m: Vec3
    duration_us: int
    force_B_N: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class MotorEfficiency:
    """Scale the thrust (and reaction moment) of one motor (1-based, profile order)."""

    t_us: int
    motor: int
    factor: float


PlantEvent = AttachPayload | DetachPayload | Disturbance | MotorEfficiency

"""Plant events of a mission: executed by the plant at an exact tick.

``t_us`` is mission time: microseconds since the flight start (the tick of the first armed
actuator frame). An event runs on the first tick whose mission time is >= its ``t_us``.
Vectors are in body FRD, positions from the body origin (the unloaded centre of mass) [m].
Each event checks its values on construction and names what is wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]

MAX_PAYLOAD_KG = 10.0
MAX_PAYLOAD_RADIUS_M = 2.0
MAX_EFFICIENCY = 1.5


class PlantEventError(ValueError):
    """A plant event with a value outside its allowed range."""


def _time(name: str, t_us: object) -> None:
    if isinstance(t_us, bool) or not isinstance(t_us, int) or t_us < 0:
        raise PlantEventError(f"{name}: t_us = {t_us!r} must be an integer >= 0 (mission time)")


def _vector(name: str, key: str, v: object, limit: float) -> Vec3:
    if not isinstance(v, tuple | list) or len(v) != 3:
        raise PlantEventError(f"{name}: {key} = {v!r}: expected 3 numbers")
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise PlantEventError(f"{name}: {key} = {v!r}: expected 3 finite numbers")
        out.append(float(x))
    if math.sqrt(sum(x * x for x in out)) > limit:
        raise PlantEventError(f"{name}: {key} = {v!r}: magnitude above the allowed {limit!r}")
    return (out[0], out[1], out[2])


@dataclass(frozen=True)
class AttachPayload:
    """Attach a point mass rigidly at a body position (mass, CoM and inertia change)."""

    t_us: int
    mass_kg: float
    position_B_m: Vec3

    def __post_init__(self) -> None:
        _time("attach_payload", self.t_us)
        m = self.mass_kg
        if isinstance(m, bool) or not isinstance(m, int | float) or not 0.0 < m <= MAX_PAYLOAD_KG:
            raise PlantEventError(
                f"attach_payload at {self.t_us} µs: mass_kg = {m!r} outside (0, {MAX_PAYLOAD_KG}]"
            )
        object.__setattr__(self, "mass_kg", float(m))
        pos = _vector("attach_payload", "position_B_m", self.position_B_m, MAX_PAYLOAD_RADIUS_M)
        object.__setattr__(self, "position_B_m", pos)


@dataclass(frozen=True)
class DetachPayload:
    """Drop the payload attached last (the vehicle's own mass properties return)."""

    t_us: int

    def __post_init__(self) -> None:
        _time("detach_payload", self.t_us)


@dataclass(frozen=True)
class Disturbance:
    """A body-fixed external torque (and optional force at the CoM) for ``duration_us``."""

    t_us: int
    torque_B_N_m: Vec3
    duration_us: int
    force_B_N: Vec3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _time("disturbance", self.t_us)
        d = self.duration_us
        if isinstance(d, bool) or not isinstance(d, int) or d <= 0:
            raise PlantEventError(
                f"disturbance at {self.t_us} µs: duration_us = {d!r} must be an integer > 0"
            )
        object.__setattr__(
            self, "torque_B_N_m", _vector("disturbance", "torque_B_N_m", self.torque_B_N_m, 100.0)
        )
        object.__setattr__(
            self, "force_B_N", _vector("disturbance", "force_B_N", self.force_B_N, 1000.0)
        )


@dataclass(frozen=True)
class MotorEfficiency:
    """Scale the thrust (and reaction moment) of one motor (1-based, profile order)."""

    t_us: int
    motor: int
    factor: float

    def __post_init__(self) -> None:
        _time("motor_efficiency", self.t_us)
        if isinstance(self.motor, bool) or self.motor not in (1, 2, 3, 4):
            raise PlantEventError(
                f"motor_efficiency at {self.t_us} µs: motor = {self.motor!r}: allowed 1..4"
            )
        f = self.factor
        if isinstance(f, bool) or not isinstance(f, int | float) or not 0.0 <= f <= MAX_EFFICIENCY:
            raise PlantEventError(
                f"motor_efficiency at {self.t_us} µs: factor = {f!r} outside [0, {MAX_EFFICIENCY}]"
            )
        object.__setattr__(self, "factor", float(f))


PlantEvent = AttachPayload | DetachPayload | Disturbance | MotorEfficiency


def check_sequence(events: tuple[PlantEvent, ...]) -> tuple[PlantEvent, ...]:
    """Events in time order (stable), each detach preceded by an attach still in place."""
    for ev in events:
        if not isinstance(ev, PlantEvent):
            raise PlantEventError(f"not a plant event: {ev!r}")
    ordered = tuple(sorted(events, key=lambda e: e.t_us))
    attached = 0
    for ev in ordered:
        if isinstance(ev, AttachPayload):
            attached += 1
        elif isinstance(ev, DetachPayload):
            if attached == 0:
                raise PlantEventError(
                    f"detach_payload at {ev.t_us} µs: no payload is attached at that time"
                )
            attached -= 1
    return ordered

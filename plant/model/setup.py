"""``PlantSetup``: everything the simulator needs to run one flight (docs/architecture.md §5).

Built in code by tests and by ``missions.mission_file.Mission.plant_setup()`` from a
mission file. Validated on construction; every error names the field, the value and what is
allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from plant.model.events import PlantEvent, check_sequence
from plant.model.params import (
    GEOMETRIES,
    GeometryProfile,
    SensorParams,
    VehicleParams,
    geometry_profile,
)

STARTS = ("hover", "ground")
PHYSICS_RATE_MIN_HZ = 1000


class SetupError(ValueError):
    """A plant setup that cannot be simulated."""


@dataclass(frozen=True)
class PlantSetup:
    """One flight of the plant.

    vehicle, sensors : the true plant and its sensor models.
    geometry : rotor layout profile, ``paper`` or ``px4_quad_x`` (both ends must agree).
    start : ``hover`` (held at ``start_height_m`` with the rotors at trim until the first
        armed actuator frame) or ``ground`` (resting on the ground).
    start_height_m : height of the body origin above the ground for a hover start [m].
    start_yaw_rad : initial heading (ZYX yaw, from north) [rad].
    events : plant events (mission time); sorted and checked here.
    seed : seeds every noise stream (same seed, same run, bit for bit).
    rate_hz : sensor tick (HIL_SENSOR rate): 1000 for our controller, 250 for PX4.
    duration_s : mission time after which the run ends (None: no limit).
    physics_substeps : physics steps per tick (None: enough for at least 1 kHz physics).
    """

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    geometry: str = "paper"
    start: str = "hover"
    start_height_m: float = 1.5
    start_yaw_rad: float = 0.0
    events: tuple[PlantEvent, ...] = ()
    seed: int = 0
    rate_hz: int = 1000
    duration_s: float | None = None
    physics_substeps: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, VehicleParams):
            raise SetupError(f"PlantSetup: vehicle = {self.vehicle!r} is not a VehicleParams")
        if not isinstance(self.sensors, SensorParams):
            raise SetupError(f"PlantSetup: sensors = {self.sensors!r} is not a SensorParams")
        if self.geometry not in GEOMETRIES:
            raise SetupError(
                f"PlantSetup: geometry = {self.geometry!r}; allowed: {', '.join(GEOMETRIES)}"
            )
        if self.start not in STARTS:
            raise SetupError(f"PlantSetup: start = {self.start!r}; allowed: {', '.join(STARTS)}")
        h = self.start_height_m
        if not isinstance(h, int | float) or not math.isfinite(h) or not 0.0 <= h <= 1000.0:
            raise SetupError(f"PlantSetup: start_height_m = {h!r} outside [0, 1000] m")
        if self.start == "hover" and h < 2.0 * self.vehicle.collision_half_extents_m[2]:
            raise SetupError(
                f"PlantSetup: start_height_m = {h!r} m is too low for a hover start (the "
                f"airframe reaches {self.vehicle.collision_half_extents_m[2]!r} m below its "
                "origin); use start = \"ground\""
            )
        if not isinstance(self.start_yaw_rad, int | float) or not math.isfinite(
            self.start_yaw_rad
        ):
            raise SetupError(f"PlantSetup: start_yaw_rad = {self.start_yaw_rad!r} not finite")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SetupError(f"PlantSetup: seed = {self.seed!r} must be an integer >= 0")
        r = self.rate_hz
        if isinstance(r, bool) or not isinstance(r, int) or not 1 <= r <= 100_000:
            raise SetupError(f"PlantSetup: rate_hz = {r!r} must be an integer in [1, 100000]")
        if 1_000_000 % r:
            raise SetupError(
                f"PlantSetup: rate_hz = {r}: the tick must be a whole number of microseconds "
                "(e.g. 250, 400, 500, 1000, 2000)"
            )
        d = self.duration_s
        if d is not None and (
            not isinstance(d, int | float) or not math.isfinite(d) or not d > 0.0
        ):
            raise SetupError(f"PlantSetup: duration_s = {d!r} must be > 0 (or None)")
        n = self.physics_substeps
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 100):
            raise SetupError(f"PlantSetup: physics_substeps = {n!r} must be in [1, 100]")
        try:
            object.__setattr__(self, "events", check_sequence(tuple(self.events)))
        except ValueError as exc:
            raise SetupError(f"PlantSetup: events: {exc}") from None

    @property
    def dt_us(self) -> int:
        """Tick period [µs]."""
        return 1_000_000 // self.rate_hz

    @property
    def substeps(self) -> int:
        """Physics steps per tick."""
        if self.physics_substeps is not None:
            return self.physics_substeps
        return max(1, math.ceil(PHYSICS_RATE_MIN_HZ / self.rate_hz))

    @property
    def duration_us(self) -> int | None:
        return None if self.duration_s is None else round(self.duration_s * 1e6)

    def geometry_profile(self) -> GeometryProfile:
        return geometry_profile(self.geometry, self.vehicle.rotor_offset_m)

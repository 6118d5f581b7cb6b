"""What one vehicle flies: design model, parameter overrides, mission items, estimator choice,
rotor geometry, tick rate and control law (the controller side of a mission file)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from controller.core.parameters import make_param_table
from controller.law.events import (
    AdaptationSwitch,
    AttitudeStep,
    ControllerEvent,
    HeightStep,
    RollPulses,
)
from controller.law.param_table import ParamError
from controller.law.params import GEOMETRIES, DesignParams

ESTIMATORS = ("filter", "truth")
LAWS = ("paper", "px4", "lee")


class SetupError(ValueError):
    """A vehicle setup that cannot be flown; the message names the field and what is allowed."""


@dataclass(frozen=True)
class VehicleSetup:
    """The controller's configuration for one flight.

    design : the nominal model (J_D, c_f,D ...); param_overrides : parameter-table values by
    name (case-insensitive), e.g. a mission's ``[controller]`` table; events : mission items
    for the onboard sequencer (``--mission``; the runner uploads them instead);
    estimator : "filter" (complementary filter on HIL_SENSOR) or "truth"
    (HIL_STATE_QUATERNION); geometry : rotor profile, "paper" or "px4_quad_x"; rate_hz : tick
    rate (1e6 / rate_hz must be whole µs); law : the baseline control law.
    """

    design: DesignParams = field(default_factory=DesignParams)
    param_overrides: Mapping[str, Any] = field(default_factory=dict)
    events: tuple[ControllerEvent, ...] = ()
    estimator: str = "filter"
    geometry: str = "paper"
    rate_hz: int = 1000
    law: str = "paper"

    def __post_init__(self) -> None:
        if not isinstance(self.design, DesignParams):
            raise SetupError(f"VehicleSetup.design must be DesignParams, got {self.design!r}")
        if self.estimator not in ESTIMATORS:
            raise SetupError(
                f"VehicleSetup.estimator = {self.estimator!r}: allowed "
                f"{', '.join(map(repr, ESTIMATORS))}"
            )
        if self.geometry not in GEOMETRIES:
            raise SetupError(
                f"VehicleSetup.geometry = {self.geometry!r}: allowed "
                f"{', '.join(map(repr, GEOMETRIES))}"
            )
        if self.law not in LAWS:
            raise SetupError(
                f"VehicleSetup.law = {self.law!r}: allowed {', '.join(map(repr, LAWS))}"
            )
        if (isinstance(self.rate_hz, bool) or not isinstance(self.rate_hz, int)
                or not 100 <= self.rate_hz <= 4000 or 1_000_000 % self.rate_hz):
            raise SetupError(
                f"VehicleSetup.rate_hz = {self.rate_hz!r}: a whole number in [100, 4000] that "
                "divides 1e6 (a tick of whole microseconds)"
            )
        object.__setattr__(self, "events", tuple(self.events))
        for i, ev in enumerate(self.events):
            if not isinstance(ev, AttitudeStep | RollPulses | AdaptationSwitch | HeightStep):
                raise SetupError(f"VehicleSetup.events[{i}] is not a controller event: {ev!r}")
            if i and ev.t_us < self.events[i - 1].t_us:
                raise SetupError(
                    f"VehicleSetup.events[{i}] at {ev.t_us} µs is before events[{i - 1}] at "
                    f"{self.events[i - 1].t_us} µs: events must be in time order"
                )
        table = make_param_table()
        try:
            table.update(dict(self.param_overrides), source="VehicleSetup.param_overrides")
        except ParamError as exc:
            raise SetupError(str(exc)) from None
        object.__setattr__(self, "param_overrides", dict(self.param_overrides))

    @property
    def dt_us(self) -> int:
        return 1_000_000 // self.rate_hz

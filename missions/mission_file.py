"""Mission files (DESIGN §6): TOML, validated on load, every error naming file, key, value and
what is allowed.

A mission has a ``[mission]`` table (name, duration, seed, mode, link, start ...), optional
``[vehicle]`` (the true plant, validated by ``plant.model.params``), ``[sensors]`` (the plant's
sensor models), ``[design]`` (the controller's nominal model, validated by
``controller.law.params``), ``[controller]`` (parameter-table values by name, case-insensitive,
plus ``law``), and ``[[event]]`` entries in time order. Plant events are executed by the plant,
controller events travel to the vehicle as mission items; both at exact ticks of mission time.

``load_mission(path)`` returns a frozen ``Mission``; ``Mission.plant_setup()`` and
``Mission.vehicle_setup()`` build what the two processes run; ``Mission.to_toml()`` writes the
mission as run, with every default filled in.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from controller.core.setup import ESTIMATORS, LAWS
from controller.law.events import ControllerEvent, encode_event
from hil_bridge.lockstep import POLICIES
from missions.mission_checks import Ctx, MissionError, no_unknown, table
from missions.mission_events import f32, parse_event, through_the_wire
from missions.toml_text import (
    TOP_KEYS,
    dataclass_lines,
    parse_toml,
    read_utf8,
    resolve_toml_path,
    toml_value,
)
from plant.model.events import PlantEvent
from plant.model.params import GEOMETRIES
from plant.model.setup import STARTS
from plant.process.plant_run import MODES

LINKS = ("udp", "tcp", "serial", "memory")  # the runner's links (memory: one process)
_CHOICES = {
    "mode": MODES,
    "link": LINKS,
    "start": STARTS,
    "geometry": GEOMETRIES,
    "estimator": ESTIMATORS,
    "policy": POLICIES,
}
MAX_DURATION_S = 2147.0  # mission items carry t_us in an int32


@dataclass(frozen=True)
class Mission:
    """A validated mission. Times are seconds here; events carry integer µs of mission time."""

    name: str
    duration_s: float
    seed: int
    mode: str
    link: str
    start: str
    start_height_m: float
    rate_hz: int
    geometry: str
    estimator: str
    policy: str
    law: str
    vehicle: Mapping[str, Any]
    sensors: Mapping[str, Any]
    design: Mapping[str, Any]
    controller: Mapping[str, Any]
    plant_events: tuple[PlantEvent, ...]
    controller_events: tuple[ControllerEvent, ...]
    source: str = "<mission>"
    description: str = ""
    raw_events: tuple[Mapping[str, Any], ...] = field(default=(), repr=False)

    # -- what the processes run -------------------------------------------------------
    def plant_setup(self):
        """The ``plant.model.setup.PlantSetup`` of this mission."""
        from plant.model.params import SensorParams, VehicleParams
        from plant.model.setup import PlantSetup

        return PlantSetup(
            vehicle=VehicleParams.from_mapping(self.vehicle, source=f"{self.source} [vehicle]"),
            sensors=SensorParams.from_mapping(self.sensors, source=f"{self.source} [sensors]"),
            geometry=self.geometry,
            start=self.start,
            start_height_m=self.start_height_m,
            events=self.plant_events,
            seed=self.seed,
            rate_hz=self.rate_hz,
            duration_s=self.duration_s,
        )

    def vehicle_setup(self):
        """The ``controller.core.setup.VehicleSetup`` of this mission (controller events included,
        for ``quadhil vehicle --mission``; the runner sends them as mission items instead)."""
        from controller.core.setup import VehicleSetup
        from controller.law.params import DesignParams

        return VehicleSetup(
            design=DesignParams.from_mapping(self.design, source=f"{self.source} [design]"),
            param_overrides=dict(self.controller),
            events=self.controller_events,
            estimator=self.estimator,
            geometry=self.geometry,
            rate_hz=self.rate_hz,
            law=self.law,
        )

    def mission_items(self) -> list:
        """The controller events as MISSION_ITEM_INT fields, in upload order."""
        return [encode_event(e) for e in self.controller_events]

    def to_toml(self) -> str:
        """The mission as run, every default filled in (plant, design, parameter table)."""
        from controller.core.parameters import PARAM_SPECS

        plant = self.plant_setup()
        vehicle = self.vehicle_setup()
        lines = [f"# mission as run (from {self.source})", "", "[mission]"]
        for key in _MISSION_KEYS:
            lines.append(f"{key} = {toml_value(getattr(self, key))}")
        lines += ["", "[vehicle]"] + dataclass_lines(plant.vehicle)
        lines += ["", "[sensors]"] + dataclass_lines(plant.sensors)
        lines += ["", "[design]"] + dataclass_lines(vehicle.design)
        lines += ["", "[controller]", f"law = {toml_value(self.law)}"]
        overrides = {k.upper(): v for k, v in self.controller.items()}
        for spec in PARAM_SPECS:
            value = overrides.get(spec.name, spec.default)
            if spec.kind == "int":
                value = int(value)
            lines.append(f"{spec.name.lower()} = {toml_value(value)}")
        for raw in self.raw_events:
            lines += ["", "[[event]]"] + [f"{k} = {toml_value(v)}" for k, v in raw.items()]
        return "\n".join(lines) + "\n"

    def with_overrides(self, **changes: Any) -> Mission:
        """The same mission with ``[mission]`` keys changed (mode, link, seed, estimator ...),
        validated as in a file."""
        ctx = Ctx(self.source, "mission (override)")
        checked: dict[str, Any] = {}
        for key, value in changes.items():
            if value is None:
                continue
            if key == "seed":
                checked[key] = ctx.integer(changes, key, lo=0, hi=2**32 - 1)
            elif key in _CHOICES:
                checked[key] = ctx.choice(changes, key, _CHOICES[key])
            else:
                raise MissionError(f"{self.source}: cannot override [mission] {key}")
        new = replace(self, **checked)
        _check_link_and_mode(new.link, new.mode, self.source)
        return new


def _check_link_and_mode(link: str, mode: str, source: str) -> None:
    if link == "memory" and mode != "lockstep":
        raise MissionError(
            f'{source}: [mission] link = "memory" with mode = {mode!r}: the in-memory link '
            "runs plant and controller in one thread and can only fly lockstep "
            '(use link = "udp", "tcp" or "serial" for real time)'
        )


# -- loading ------------------------------------------------------------------------------
def shipped_missions() -> dict[str, Path]:
    """Missions shipped in the package, by name (file stem with dashes)."""
    folder = resources.files("missions") / "data"
    out = {}
    for entry in folder.iterdir():
        if entry.name.endswith(".toml"):
            out[entry.name[: -len(".toml")].replace("_", "-")] = Path(str(entry))
    return dict(sorted(out.items()))


def resolve_mission_path(name_or_path: str | Path) -> Path:
    """A path to an existing file, or the name of a shipped mission."""
    return resolve_toml_path(name_or_path, shipped_missions(), "mission", MissionError)


def load_mission(name_or_path: str | Path, **overrides: Any) -> Mission:
    """Read, validate and return a mission; ``overrides`` replace ``[mission]`` keys."""
    path = resolve_mission_path(name_or_path)
    return parse_mission(read_utf8(path, MissionError), source=str(path), **overrides)


def parse_mission(text: str, *, source: str = "<mission>", **overrides: Any) -> Mission:
    return _build(parse_toml(text, source, MissionError), source, overrides)


def mission_from_tables(doc: Mapping[str, Any], *, source: str = "<mission>") -> Mission:
    """A mission from its TOML tables as ``tomllib`` reads them (e.g. a campaign's flight)."""
    return _build(doc, source, {})


def _build(doc: Mapping[str, Any], source: str, overrides: Mapping[str, Any]) -> Mission:
    no_unknown(doc, TOP_KEYS, source, "top level", what="table")
    if "mission" not in doc:
        raise MissionError(f"{source}: missing the [mission] table")
    m = dict(table(doc, "mission", source))
    for key, value in overrides.items():
        if value is not None:
            m[key] = value
    ctx = Ctx(source, "mission")
    no_unknown(m, _MISSION_KEYS, source, "[mission]")
    name = ctx.string(m, "name", default=Path(source).stem)
    description = ctx.string(m, "description", default="")
    duration_s = ctx.number(m, "duration_s", lo=0.0, hi=MAX_DURATION_S, lo_open=True)
    seed = ctx.integer(m, "seed", default=0, lo=0, hi=2**32 - 1)
    mode = ctx.choice(m, "mode", MODES, default="lockstep")
    link = ctx.choice(m, "link", LINKS, default="udp")
    start = ctx.choice(m, "start", STARTS, default="hover")
    start_height_m = ctx.number(m, "start_height_m", default=1.5, lo=0.0, hi=100.0)
    if start == "hover" and start_height_m < 0.3:
        raise MissionError(
            f"{source}: [mission] start_height_m = {start_height_m!r}: a hover start needs "
            'at least 0.3 m (or start = "ground")'
        )
    rate_hz = ctx.integer(m, "rate_hz", default=1000, lo=100, hi=4000)
    if 1_000_000 % rate_hz:
        raise MissionError(
            f"{source}: [mission] rate_hz = {rate_hz}: the tick must be a whole number of "
            "microseconds (e.g. 250, 400, 500, 1000, 2000)"
        )
    geometry = ctx.choice(m, "geometry", GEOMETRIES, default="paper")
    estimator = ctx.choice(m, "estimator", ESTIMATORS, default="filter")
    policy = ctx.choice(m, "policy", POLICIES, default="strict")
    _check_link_and_mode(link, mode, source)

    vehicle = dict(table(doc, "vehicle", source))
    sensors = dict(table(doc, "sensors", source))
    design = dict(table(doc, "design", source))
    controller = dict(table(doc, "controller", source))
    law = controller.pop("law", "paper")
    if law not in LAWS:
        raise MissionError(
            f"{source}: [controller] law = {law!r}: allowed {', '.join(map(repr, LAWS))}"
        )
    controller = _check_controller_params(controller, source)
    _site_defaults(controller, sensors, source)

    raw_events = doc.get("event", [])
    if not isinstance(raw_events, list) or not all(isinstance(e, dict) for e in raw_events):
        raise MissionError(f"{source}: event must be an array of tables ([[event]])")
    plant_events: list[PlantEvent] = []
    controller_events: list[ControllerEvent] = []
    filled: list[dict[str, Any]] = []
    last_t = -math.inf
    for i, raw in enumerate(raw_events):
        ev, full = parse_event(raw, i, source, duration_s, last_t)
        last_t = full["t_s"]
        filled.append(full)
        if isinstance(ev, ControllerEvent):
            # the wire carries float32 mission items: round-trip now, so that the in-memory
            # and the networked runs fly the very same values
            controller_events.append(through_the_wire(ev))
        else:
            plant_events.append(ev)

    mission = Mission(
        name=name,
        duration_s=duration_s,
        seed=seed,
        mode=mode,
        link=link,
        start=start,
        start_height_m=start_height_m,
        rate_hz=rate_hz,
        geometry=geometry,
        estimator=estimator,
        policy=policy,
        law=law,
        vehicle=vehicle,
        sensors=sensors,
        design=design,
        controller=controller,
        plant_events=tuple(plant_events),
        controller_events=tuple(controller_events),
        source=source,
        description=description,
        raw_events=tuple(filled),
    )
    _check_sections(mission)
    return mission


_MISSION_KEYS = (
    "name",
    "description",
    "duration_s",
    "seed",
    "mode",
    "link",
    "start",
    "start_height_m",
    "rate_hz",
    "geometry",
    "estimator",
    "policy",
)

def _check_controller_params(values: Mapping[str, Any], source: str) -> dict[str, Any]:
    from controller.core.parameters import PARAM_SPECS
    from controller.law.param_table import ParamError, ParamTable

    table = ParamTable(PARAM_SPECS)
    out = {}
    for key, value in values.items():
        if key.upper() not in table:
            raise MissionError(
                f"{source}: [controller] {key} = {value!r}: unknown parameter; known: law, "
                + ", ".join(s.name.lower() for s in table)
            )
        try:
            value = table.set(key, value)
        except ParamError as exc:
            raise MissionError(f"{source}: [controller] {key} = {value!r}: {exc}") from None
        if isinstance(value, float):
            # parameters travel as float32 (PARAM_SET): fly that value on every link
            value = f32(value)
        out[table.spec(key).name] = value
    return out


def _site_defaults(controller: dict[str, Any], sensors: Mapping[str, Any], source: str) -> None:
    """The site configuration of the autopilot follows the flying site, as a user sets it
    (PX4 takes the declination from its magnetic model): the magnetic declination and the
    ground altitude for the barometer, unless ``[controller]`` sets them."""
    from plant.model.params import SensorParams

    try:
        site = SensorParams.from_mapping(sensors, source=f"{source} [sensors]")
    except ValueError as exc:
        raise MissionError(str(exc)) from None
    if "EST_MAG_DECL" not in controller:
        controller["EST_MAG_DECL"] = f32(math.radians(site.mag_declination_deg))
    if "EST_GND_ALT" not in controller:
        controller["EST_GND_ALT"] = f32(site.home_alt_m)


def _check_sections(mission: Mission) -> None:
    """Let the plant and the controller validate their own tables now, before any process."""
    try:
        mission.plant_setup()
        mission.vehicle_setup()
    except MissionError:
        raise
    except (ValueError, TypeError) as exc:
        raise MissionError(str(exc)) from None



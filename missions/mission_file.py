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
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from controller.law.events import (
    LIMITS,
    AdaptationSwitch,
    AttitudeStep,
    ControllerEvent,
    HeightStep,
    RollPulses,
    decode_event,
    encode_event,
)
from missions.toml_text import parse_toml, read_utf8, resolve_toml_path
from plant.model.events import (
    AttachPayload,
    DetachPayload,
    Disturbance,
    MotorEfficiency,
    PlantEvent,
)

MODES = ("lockstep", "realtime")
LINKS = ("udp", "tcp", "serial", "memory")
STARTS = ("hover", "ground")
GEOMETRIES = ("paper", "px4_quad_x")
ESTIMATORS = ("filter", "truth")
POLICIES = ("strict", "px4")
LAWS = ("paper", "px4", "lee")
_CHOICES = {
    "mode": MODES,
    "link": LINKS,
    "start": STARTS,
    "geometry": GEOMETRIES,
    "estimator": ESTIMATORS,
    "policy": POLICIES,
}
MAX_DURATION_S = 2147.0  # mission items carry t_us in an int32
FRAME_RADIUS_M = 0.20  # a payload must sit on the airframe: |(x, y)| <= arm 0.175 m + margin
FRAME_HALF_HEIGHT_M = 0.10


class MissionError(ValueError):
    """A mission file that cannot be flown; the message names file, key, value and the rule."""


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
            lines.append(f"{key} = {_toml_value(getattr(self, key))}")
        lines += ["", "[vehicle]"] + _dataclass_lines(plant.vehicle)
        lines += ["", "[sensors]"] + _dataclass_lines(plant.sensors)
        lines += ["", "[design]"] + _dataclass_lines(vehicle.design)
        lines += ["", "[controller]", f"law = {_toml_value(self.law)}"]
        overrides = {k.upper(): v for k, v in self.controller.items()}
        for spec in PARAM_SPECS:
            value = overrides.get(spec.name, spec.default)
            if spec.kind == "int":
                value = int(value)
            lines.append(f"{spec.name.lower()} = {_toml_value(value)}")
        for raw in self.raw_events:
            lines += ["", "[[event]]"] + [f"{k} = {_toml_value(v)}" for k, v in raw.items()]
        return "\n".join(lines) + "\n"

    def with_overrides(self, **changes: Any) -> Mission:
        """The same mission with ``[mission]`` keys changed (mode, link, seed, estimator ...),
        validated as in a file."""
        ctx = _Ctx(self.source, "mission (override)")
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


_TOP_KEYS = ("mission", "vehicle", "sensors", "design", "controller", "event")


def _build(doc: Mapping[str, Any], source: str, overrides: Mapping[str, Any]) -> Mission:
    _no_unknown(doc, _TOP_KEYS, source, "top level", what="table")
    if "mission" not in doc:
        raise MissionError(f"{source}: missing the [mission] table")
    m = dict(_table(doc, "mission", source))
    for key, value in overrides.items():
        if value is not None:
            m[key] = value
    ctx = _Ctx(source, "mission")
    _no_unknown(m, _MISSION_KEYS, source, "[mission]")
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

    vehicle = dict(_table(doc, "vehicle", source))
    sensors = dict(_table(doc, "sensors", source))
    design = dict(_table(doc, "design", source))
    controller = dict(_table(doc, "controller", source))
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
        ev, full = _event(raw, i, source, duration_s, last_t)
        last_t = full["t_s"]
        filled.append(full)
        if isinstance(ev, ControllerEvent):
            # the wire carries float32 mission items: round-trip now, so that the in-memory
            # and the networked runs fly the very same values
            controller_events.append(_through_the_wire(ev))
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

_EVENT_KEYS: dict[str, dict[str, Any]] = {
    # action: {key: default (or REQUIRED)}
    "height": {"height_m": "REQUIRED"},
    "attitude": {"roll_deg": 0.0, "pitch_deg": 0.0, "yaw_deg": 0.0},
    "roll_pulses": {
        "amplitude_deg": "REQUIRED",
        "width_s": "REQUIRED",
        "count": 1,
        "gap_s": 0.0,
        "alternate": True,
    },
    "adaptation": {"enabled": "REQUIRED"},
    "attach_payload": {"mass_kg": "REQUIRED", "position_m": "REQUIRED"},
    "detach_payload": {},
    "disturbance": {"torque_N_m": "REQUIRED", "duration_s": "REQUIRED", "force_N": [0.0, 0.0, 0.0]},
    "motor_efficiency": {"motor": "REQUIRED", "factor": "REQUIRED"},
}


def _event(raw: Mapping[str, Any], i: int, source: str, duration_s: float, last_t: float):
    where = f"event {i + 1}"
    ctx = _Ctx(source, where)
    action = raw.get("action")
    if action is None:
        raise MissionError(f"{source}: [{where}] has no action; allowed: {', '.join(_EVENT_KEYS)}")
    if action not in _EVENT_KEYS:
        raise MissionError(
            f"{source}: [{where}] action = {action!r}: unknown action; allowed: "
            f"{', '.join(_EVENT_KEYS)}"
        )
    spec = _EVENT_KEYS[action]
    _no_unknown(raw, ("t_s", "action", *spec), source, f"[{where}] ({action})")
    t_s = ctx.number(raw, "t_s", lo=0.0, hi=duration_s)
    if t_s < last_t:
        raise MissionError(
            f"{source}: [{where}] t_s = {t_s!r}: events must be in time order (the previous "
            f"event is at {last_t!r} s)"
        )
    t_us = int(round(t_s * 1e6))
    full: dict[str, Any] = {"t_s": t_s, "action": action}
    if action == "height":
        h = ctx.number(raw, "height_m", **_limit("height_m"))
        full["height_m"] = h
        return HeightStep(t_us, h), full
    if action == "attitude":
        r = ctx.number(raw, "roll_deg", default=0.0, **_limit("roll_deg"))
        p = ctx.number(raw, "pitch_deg", default=0.0, **_limit("pitch_deg"))
        y = ctx.number(raw, "yaw_deg", default=0.0, **_limit("yaw_deg"))
        full.update(roll_deg=r, pitch_deg=p, yaw_deg=y)
        return AttitudeStep(t_us, math.radians(r), math.radians(p), math.radians(y)), full
    if action == "roll_pulses":
        a = ctx.number(raw, "amplitude_deg", **_limit("amplitude_deg"))
        w = ctx.number(raw, "width_s", **_limit("width_s"))
        n = ctx.integer(raw, "count", default=1, lo=int(LIMITS["count"].lo),
                        hi=int(LIMITS["count"].hi))
        g = ctx.number(raw, "gap_s", default=0.0, **_limit("gap_s"))
        alt = ctx.boolean(raw, "alternate", default=True)
        end = t_s + n * w + (n - 1) * g
        if end > duration_s + 1e-9:
            raise MissionError(
                f"{source}: [{where}] roll_pulses at t_s = {t_s!r}: {n} pulses of {w!r} s with "
                f"gaps of {g!r} s end at {end:.3f} s, after the end of the mission "
                f"(duration_s = {duration_s!r})"
            )
        full.update(amplitude_deg=a, width_s=w, count=n, gap_s=g, alternate=alt)
        return RollPulses(
            t_us, math.radians(a), int(round(w * 1e6)), n, int(round(g * 1e6)), alt
        ), full
    if action == "adaptation":
        en = ctx.boolean(raw, "enabled")
        full["enabled"] = en
        return AdaptationSwitch(t_us, en), full
    if action == "attach_payload":
        mass = ctx.number(raw, "mass_kg", lo=0.0, hi=0.5, lo_open=True)
        pos = ctx.vector(raw, "position_m", lo=-1.0, hi=1.0)
        radial = math.hypot(pos[0], pos[1])
        if radial > FRAME_RADIUS_M or abs(pos[2]) > FRAME_HALF_HEIGHT_M:
            raise MissionError(
                f"{source}: [{where}] position_m = {list(pos)!r}: the payload must sit on the "
                f"airframe: horizontal distance <= {FRAME_RADIUS_M} m from the centre (this "
                f"one: {radial:.3f} m) and |z| <= {FRAME_HALF_HEIGHT_M} m"
            )
        full.update(mass_kg=mass, position_m=list(pos))
        return AttachPayload(t_us, mass, pos), full
    if action == "detach_payload":
        return DetachPayload(t_us), full
    if action == "disturbance":
        tau = ctx.vector(raw, "torque_N_m", lo=-2.0, hi=2.0)
        dur = ctx.number(raw, "duration_s", lo=0.0, hi=duration_s, lo_open=True)
        force = ctx.vector(raw, "force_N", default=(0.0, 0.0, 0.0), lo=-20.0, hi=20.0)
        if t_s + dur > duration_s + 1e-9:
            raise MissionError(
                f"{source}: [{where}] disturbance at t_s = {t_s!r} lasting {dur!r} s ends after "
                f"the end of the mission (duration_s = {duration_s!r})"
            )
        full.update(torque_N_m=list(tau), duration_s=dur, force_N=list(force))
        return Disturbance(t_us, tau, int(round(dur * 1e6)), force), full
    # motor_efficiency
    motor = ctx.integer(raw, "motor", lo=1, hi=4)
    factor = ctx.number(raw, "factor", lo=0.0, hi=1.5)
    full.update(motor=motor, factor=factor)
    return MotorEfficiency(t_us, motor, factor), full


_F32 = struct.Struct("<f")


def _f32(v: float) -> float:
    """``v`` as a float32 carries it (PARAM_SET values, MISSION_ITEM_INT params and z)."""
    return _F32.unpack(_F32.pack(v))[0]


def _limit(name: str) -> dict[str, Any]:
    """``_Ctx.number``'s range of a controller event value (``controller.law.events.LIMITS``)."""
    lim = LIMITS[name]
    return {"lo": lim.lo, "hi": lim.hi, "lo_open": lim.lo_open}


def _through_the_wire(event: ControllerEvent) -> ControllerEvent:
    item = encode_event(event)
    wire = item._replace(
        param1=_f32(item.param1),
        param2=_f32(item.param2),
        param3=_f32(item.param3),
        param4=_f32(item.param4),
        z=_f32(item.z),
    )
    return decode_event(wire)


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
            value = _f32(value)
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
        controller["EST_MAG_DECL"] = _f32(math.radians(site.mag_declination_deg))
    if "EST_GND_ALT" not in controller:
        controller["EST_GND_ALT"] = _f32(site.home_alt_m)


def _check_sections(mission: Mission) -> None:
    """Let the plant and the controller validate their own tables now, before any process."""
    try:
        mission.plant_setup()
        mission.vehicle_setup()
    except MissionError:
        raise
    except (ValueError, TypeError) as exc:
        raise MissionError(str(exc)) from None


# -- small validators ---------------------------------------------------------------------
def _table(doc: Mapping[str, Any], name: str, source: str) -> Mapping[str, Any]:
    t = doc.get(name, {})
    if not isinstance(t, dict):
        raise MissionError(f"{source}: {name} must be a table ([{name}]), got {t!r}")
    return t


def _no_unknown(
    t: Mapping[str, Any], allowed: Sequence[str], source: str, where: str, what: str = "key"
) -> None:
    for key in t:
        if key not in allowed:
            raise MissionError(
                f"{source}: {where} {key} = {_short(t[key])}: unknown {what}; allowed: "
                f"{', '.join(allowed)}"
            )


def _short(v: Any) -> str:
    s = repr(v)
    return s if len(s) < 60 else s[:57] + "..."


@dataclass(frozen=True)
class _Ctx:
    source: str
    where: str

    def _err(self, key: str, value: Any, rule: str) -> MissionError:
        return MissionError(f"{self.source}: [{self.where}] {key} = {_short(value)}: {rule}")

    def _get(self, t: Mapping[str, Any], key: str, default: Any) -> Any:
        if key in t:
            return t[key]
        if default is None:
            raise MissionError(f"{self.source}: [{self.where}] missing required key {key}")
        return default

    def number(self, t, key, *, default=None, lo=-math.inf, hi=math.inf, lo_open=False) -> float:
        v = self._get(t, key, default)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self._err(key, v, "must be a number")
        v = float(v)
        if math.isnan(v) or math.isinf(v):
            raise self._err(key, v, "must be finite")
        if (v <= lo if lo_open else v < lo) or v > hi:
            lo_s = f"({lo:g}" if lo_open else f"[{lo:g}"
            raise self._err(key, v, f"allowed range {lo_s}, {hi:g}]")
        return v

    def integer(self, t, key, *, default=None, lo=-(2**63), hi=2**63) -> int:
        v = self._get(t, key, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self._err(key, v, "must be a whole number")
        if not lo <= v <= hi:
            raise self._err(key, v, f"allowed range [{lo}, {hi}]")
        return v

    def string(self, t, key, *, default=None) -> str:
        v = self._get(t, key, default)
        if not isinstance(v, str):
            raise self._err(key, v, "must be a string")
        return v

    def choice(self, t, key, allowed: Sequence[str], *, default=None) -> str:
        v = self._get(t, key, default)
        if v not in allowed:
            raise self._err(key, v, f"allowed: {', '.join(map(repr, allowed))}")
        return v

    def boolean(self, t, key, *, default=None) -> bool:
        v = self._get(t, key, default)
        if not isinstance(v, bool):
            raise self._err(key, v, "must be true or false")
        return v

    def vector(self, t, key, *, default=None, lo=-math.inf, hi=math.inf):
        v = self._get(t, key, default)
        if (
            not isinstance(v, list | tuple)
            or len(v) != 3
            or any(isinstance(x, bool) or not isinstance(x, int | float) for x in v)
        ):
            raise self._err(key, v, "must be a list of 3 numbers [x, y, z] (body FRD)")
        out = tuple(float(x) for x in v)
        if any(math.isnan(x) or math.isinf(x) or not lo <= x <= hi for x in out):
            raise self._err(key, v, f"each component must be finite and in [{lo:g}, {hi:g}]")
        return out


# -- writing ------------------------------------------------------------------------------
def tables_to_toml(doc: Mapping[str, Any], header: str = "") -> str:
    """TOML text of mission tables (``[mission]`` ... and ``[[event]]``) that parses back to
    the very same tables (``mission_from_tables`` of either flies the same flight; unlike
    ``Mission.to_toml``, no default is written, so none is rounded through float32)."""
    lines = [f"# {line}" for line in header.splitlines()]
    for name in _TOP_KEYS:
        if name not in doc:
            continue
        rows = doc[name] if name == "event" else [doc[name]]
        for table in rows:
            lines += ["", f"[[{name}]]" if name == "event" else f"[{name}]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines).lstrip("\n") + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v) or math.isnan(v):
            raise ValueError(f"cannot write {v!r} to TOML")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} to TOML")


def _dataclass_lines(obj: Any) -> list[str]:
    if not is_dataclass(obj):
        raise TypeError(f"{obj!r} is not a dataclass")
    lines = []
    for f in fields(obj):
        if f.name.startswith("_"):
            continue
        value = getattr(obj, f.name)
        if is_dataclass(value) or isinstance(value, dict):
            continue  # nested tables are derived (e.g. geometry); the scalars define them
        try:
            lines.append(f"{f.name} = {_toml_value(value)}")
        except TypeError:
            continue
    return lines

"""The ``[[event]]`` entries of a mission file: each action's keys stated once (``EVENTS``:
kind, default, range), read and checked by ``parse_event`` into the owner's record
(``controller.law.events`` for the controller, ``plant.model.events`` for the plant).

The controller's ranges are its own (``controller.law.events.LIMITS``: what a mission item
may carry); controller events are rounded through float32 as the mission items carry them
(``through_the_wire``), so the in-memory and the networked runs fly the very same values.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass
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
from missions.mission_checks import Ctx, MissionError, no_unknown
from plant.model.events import AttachPayload, DetachPayload, Disturbance, MotorEfficiency

FRAME_RADIUS_M = 0.20  # a payload must sit on the airframe: |(x, y)| <= arm 0.175 m + margin
FRAME_HALF_HEIGHT_M = 0.10
DURATION = "duration_s"  # a range's end that is the mission's duration


@dataclass(frozen=True)
class Key:
    """One key of an event: ``kind`` number | integer | boolean | vector (3 numbers, body
    FRD); ``default`` None = required; the range [lo, hi] ((lo, hi] when ``lo_open``),
    ``hi`` = DURATION for the mission's duration."""

    kind: str
    default: Any = None
    lo: float = -math.inf
    hi: float | str = math.inf
    lo_open: bool = False


def _law(name: str, default: Any = None) -> Key:
    """A controller event's number with the controller's own range (``LIMITS``)."""
    lim = LIMITS[name]
    return Key("number", default, lim.lo, lim.hi, lim.lo_open)


EVENTS: dict[str, dict[str, Key]] = {
    "height": {"height_m": _law("height_m")},
    "attitude": {
        "roll_deg": _law("roll_deg", 0.0),
        "pitch_deg": _law("pitch_deg", 0.0),
        "yaw_deg": _law("yaw_deg", 0.0),
    },
    "roll_pulses": {
        "amplitude_deg": _law("amplitude_deg"),
        "width_s": _law("width_s"),
        "count": Key("integer", 1, int(LIMITS["count"].lo), int(LIMITS["count"].hi)),
        "gap_s": _law("gap_s", 0.0),
        "alternate": Key("boolean", True),
    },
    "adaptation": {"enabled": Key("boolean")},
    "attach_payload": {
        "mass_kg": Key("number", lo=0.0, hi=0.5, lo_open=True),
        "position_m": Key("vector", lo=-1.0, hi=1.0),
    },
    "detach_payload": {},
    "disturbance": {
        "torque_N_m": Key("vector", lo=-2.0, hi=2.0),
        "duration_s": Key("number", lo=0.0, hi=DURATION, lo_open=True),
        "force_N": Key("vector", (0.0, 0.0, 0.0), -20.0, 20.0),
    },
    "motor_efficiency": {
        "motor": Key("integer", lo=1, hi=4),
        "factor": Key("number", lo=0.0, hi=1.5),
    },
}


def _us(s: float) -> int:
    return int(round(s * 1e6))


def _roll_pulses(t_us: int, t_s: float, v: dict[str, Any], duration_s: float, where: str):
    a, w, n, g = v["amplitude_deg"], v["width_s"], v["count"], v["gap_s"]
    end = t_s + n * w + (n - 1) * g
    if end > duration_s + 1e-9:
        raise MissionError(
            f"{where} roll_pulses at t_s = {t_s!r}: {n} pulses of {w!r} s with "
            f"gaps of {g!r} s end at {end:.3f} s, after the end of the mission "
            f"(duration_s = {duration_s!r})"
        )
    return RollPulses(t_us, math.radians(a), _us(w), n, _us(g), v["alternate"])


def _attach_payload(t_us: int, t_s: float, v: dict[str, Any], duration_s: float, where: str):
    pos = v["position_m"]
    radial = math.hypot(pos[0], pos[1])
    if radial > FRAME_RADIUS_M or abs(pos[2]) > FRAME_HALF_HEIGHT_M:
        raise MissionError(
            f"{where} position_m = {list(pos)!r}: the payload must sit on the "
            f"airframe: horizontal distance <= {FRAME_RADIUS_M} m from the centre (this "
            f"one: {radial:.3f} m) and |z| <= {FRAME_HALF_HEIGHT_M} m"
        )
    return AttachPayload(t_us, v["mass_kg"], pos)


def _disturbance(t_us: int, t_s: float, v: dict[str, Any], duration_s: float, where: str):
    dur = v["duration_s"]
    if t_s + dur > duration_s + 1e-9:
        raise MissionError(
            f"{where} disturbance at t_s = {t_s!r} lasting {dur!r} s ends after "
            f"the end of the mission (duration_s = {duration_s!r})"
        )
    return Disturbance(t_us, v["torque_N_m"], _us(dur), v["force_N"])


_Build = Callable[[int, float, dict[str, Any], float, str], Any]
_BUILD: dict[str, _Build] = {
    "height": lambda t_us, t_s, v, d, w: HeightStep(t_us, v["height_m"]),
    "attitude": lambda t_us, t_s, v, d, w: AttitudeStep(
        t_us, math.radians(v["roll_deg"]), math.radians(v["pitch_deg"]),
        math.radians(v["yaw_deg"]),
    ),
    "roll_pulses": _roll_pulses,
    "adaptation": lambda t_us, t_s, v, d, w: AdaptationSwitch(t_us, v["enabled"]),
    "attach_payload": _attach_payload,
    "detach_payload": lambda t_us, t_s, v, d, w: DetachPayload(t_us),
    "disturbance": _disturbance,
    "motor_efficiency": lambda t_us, t_s, v, d, w: MotorEfficiency(t_us, v["motor"], v["factor"]),
}  # fmt: skip
assert _BUILD.keys() == EVENTS.keys()


def _read(ctx: Ctx, raw: Mapping[str, Any], key: str, k: Key, duration_s: float) -> Any:
    if k.kind == "boolean":
        return ctx.boolean(raw, key, default=k.default)
    if k.kind == "integer":
        return ctx.integer(raw, key, default=k.default, lo=k.lo, hi=k.hi)
    if k.kind == "vector":
        return ctx.vector(raw, key, default=k.default, lo=k.lo, hi=k.hi)
    hi = duration_s if k.hi == DURATION else k.hi
    return ctx.number(raw, key, default=k.default, lo=k.lo, hi=hi, lo_open=k.lo_open)


def parse_event(raw: Mapping[str, Any], i: int, source: str, duration_s: float, last_t: float):
    """Event ``i`` (0-based) of a mission of ``duration_s``, after an event at ``last_t`` [s]:
    (the plant's or the controller's event record, the entry with every default filled in)."""
    where = f"event {i + 1}"
    ctx = Ctx(source, where)
    action = raw.get("action")
    if action is None:
        raise MissionError(f"{source}: [{where}] has no action; allowed: {', '.join(EVENTS)}")
    if action not in EVENTS:
        raise MissionError(
            f"{source}: [{where}] action = {action!r}: unknown action; allowed: "
            f"{', '.join(EVENTS)}"
        )
    spec = EVENTS[action]
    no_unknown(raw, ("t_s", "action", *spec), source, f"[{where}] ({action})")
    t_s = ctx.number(raw, "t_s", lo=0.0, hi=duration_s)
    if t_s < last_t:
        raise MissionError(
            f"{source}: [{where}] t_s = {t_s!r}: events must be in time order (the previous "
            f"event is at {last_t!r} s)"
        )
    values = {key: _read(ctx, raw, key, k, duration_s) for key, k in spec.items()}
    full: dict[str, Any] = {"t_s": t_s, "action": action}
    full.update((key, list(v) if spec[key].kind == "vector" else v) for key, v in values.items())
    event = _BUILD[action](_us(t_s), t_s, values, duration_s, f"{source}: [{where}]")
    return event, full


_F32 = struct.Struct("<f")


def f32(v: float) -> float:
    """``v`` as a float32 carries it (PARAM_SET values, MISSION_ITEM_INT params and z)."""
    return _F32.unpack(_F32.pack(v))[0]


def through_the_wire(event: ControllerEvent) -> ControllerEvent:
    """``event`` as the vehicle gets it from its MISSION_ITEM_INT (float32 params and z)."""
    item = encode_event(event)
    wire = item._replace(
        param1=f32(item.param1),
        param2=f32(item.param2),
        param3=f32(item.param3),
        param4=f32(item.param4),
        z=f32(item.z),
    )
    return decode_event(wire)

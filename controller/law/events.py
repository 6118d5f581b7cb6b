"""Controller events of a mission, their allowed values, and their encoding as MAVLink mission
items.

Controller events run on the vehicle's own sequencer at an exact tick of simulation time, so
a lockstep mission is deterministic whatever the machine's speed. ``t_us`` is mission time:
microseconds since the flight start, the first tick the vehicle flies armed.

On the wire each event is one ``MISSION_ITEM_INT`` with a ``MAV_CMD_USER_*`` command
(frame MAV_FRAME_MISSION); ``x`` carries ``t_us`` (int32: missions up to 2147 s), the
parameters carry the event's values in the units named below.

| event            | command        | param1 .. param4                              | z           |
|------------------|----------------|-----------------------------------------------|-------------|
| AttitudeStep     | USER_1 (31010) | roll, pitch, yaw [deg], -                     | -           |
| RollPulses       | USER_2 (31011) | amplitude [deg], width [s], count, gap [s]    | alternate   |
| AdaptationSwitch | USER_3 (31012) | enabled 0/1, -, -, -                          | -           |
| HeightStep       | USER_4 (31013) | height [m], -, -, -                           | -           |

Angles travel in degrees (as in mission files) and are held in radians here; durations travel
in seconds as float32 and are rounded to whole microseconds on decoding. ``LIMITS`` is the one
schema of their values: the mission file checks a file against it, ``decode_event`` every
mission item (so a ground station cannot upload what a mission file may not hold).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

MAV_CMD_USER_1 = 31010
MAV_CMD_USER_2 = 31011
MAV_CMD_USER_3 = 31012
MAV_CMD_USER_4 = 31013
MAV_FRAME_MISSION = 2
INT32_MAX = 2**31 - 1


class EventError(ValueError):
    """A mission item that is not a valid controller event; ``field``: the item field at
    fault (1..4: param1..param4, 5: x, 7: z; None: not one field)."""

    def __init__(self, message: str, field: int | None = None):
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class Limit:
    """The allowed range of one event value, in the units of the mission file and of the
    mission item: [lo, hi], or (lo, hi] when ``lo_open``."""

    lo: float
    hi: float
    lo_open: bool = False

    def holds(self, v: float) -> bool:
        """Within the range, to float32 precision (mission items carry float32)."""
        slack = 1e-6 * max(1.0, abs(self.lo), abs(self.hi))
        above = v > self.lo - slack if not self.lo_open else v > self.lo
        return above and v <= self.hi + slack

    def text(self) -> str:
        return f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]"


# The one schema of controller event values: the mission file checks them on load, the
# vehicle checks every mission item against the same ranges (whoever uploaded it).
LIMITS: dict[str, Limit] = {
    "height_m": Limit(0.2, 100.0),
    "roll_deg": Limit(-180.0, 180.0),
    "pitch_deg": Limit(-90.0, 90.0),
    "yaw_deg": Limit(-180.0, 180.0),
    "amplitude_deg": Limit(0.0, 90.0, lo_open=True),
    "width_s": Limit(0.0, 60.0, lo_open=True),
    "count": Limit(1, 1000),
    "gap_s": Limit(0.0, 60.0),
}
# Which field of the mission item carries each value (1..4: param1..param4).
ITEM_FIELDS: dict[int, dict[str, int]] = {
    MAV_CMD_USER_1: {"roll_deg": 1, "pitch_deg": 2, "yaw_deg": 3},
    MAV_CMD_USER_2: {"amplitude_deg": 1, "width_s": 2, "count": 3, "gap_s": 4},
    MAV_CMD_USER_4: {"height_m": 1},
}


def _check_limits(cmd: int, x: int, params: tuple[float, float, float, float]) -> None:
    for name, k in ITEM_FIELDS.get(cmd, {}).items():
        v, lim = params[k - 1], LIMITS[name]
        if not lim.holds(v):
            raise EventError(
                f"mission item {cmd} at {x} µs: {name} (param{k}) = {v:g} outside the "
                f"allowed range {lim.text()}",
                field=k,
            )


@dataclass(frozen=True)
class AttitudeStep:
    """Step the reference attitude q_r to the ZYX Euler angles given [rad]."""

    t_us: int
    roll_rad: float
    pitch_rad: float
    yaw_rad: float


@dataclass(frozen=True)
class RollPulses:
    """A train of roll reference pulses generated onboard (paper §IV-B).

    Pulse k (0-based) starts at ``t_us + k*(width_us + gap_us)``, lasts ``width_us`` at
    ``±amplitude_rad`` about the roll set point in force before the train (sign alternates
    from + when ``alternate``), then the reference returns to that set point.
    """

    t_us: int
    amplitude_rad: float
    width_us: int
    count: int
    gap_us: int
    alternate: bool


@dataclass(frozen=True)
class AdaptationSwitch:
    """Switch the MRAC augmentation on or off."""

    t_us: int
    enabled: bool


@dataclass(frozen=True)
class HeightStep:
    """Step the height set point [m above the ground, positive up]."""

    t_us: int
    height_m: float


ControllerEvent = AttitudeStep | RollPulses | AdaptationSwitch | HeightStep


class MissionItemFields(NamedTuple):
    """The fields of a MISSION_ITEM_INT that carry a controller event."""

    command: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float


def _us(seconds: float) -> int:
    return round(seconds * 1e6)


def encode_event(event: ControllerEvent) -> MissionItemFields:
    """Controller event -> mission item fields."""
    if not 0 <= event.t_us <= INT32_MAX:
        raise EventError(f"event time {event.t_us} µs outside 0..{INT32_MAX} µs")
    if isinstance(event, AttitudeStep):
        return MissionItemFields(
            MAV_CMD_USER_1,
            math.degrees(event.roll_rad),
            math.degrees(event.pitch_rad),
            math.degrees(event.yaw_rad),
            0.0,
            event.t_us,
            0,
            0.0,
        )
    if isinstance(event, RollPulses):
        return MissionItemFields(
            MAV_CMD_USER_2,
            math.degrees(event.amplitude_rad),
            event.width_us * 1e-6,
            float(event.count),
            event.gap_us * 1e-6,
            event.t_us,
            0,
            1.0 if event.alternate else 0.0,
        )
    if isinstance(event, AdaptationSwitch):
        return MissionItemFields(
            MAV_CMD_USER_3, 1.0 if event.enabled else 0.0, 0.0, 0.0, 0.0, event.t_us, 0, 0.0
        )
    if isinstance(event, HeightStep):
        return MissionItemFields(MAV_CMD_USER_4, event.height_m, 0.0, 0.0, 0.0, event.t_us, 0, 0.0)
    raise EventError(f"not a controller event: {event!r}")


def decode_event(item: MissionItemFields) -> ControllerEvent:
    """Mission item fields -> controller event; raises EventError on anything else."""
    cmd, p1, p2, p3, p4, x, _y, z = item
    values = (p1, p2, p3, p4, z)
    if any(math.isnan(v) or math.isinf(v) for v in values if v is not None):
        raise EventError(f"mission item {cmd}: non-finite parameter in {values}")
    if x < 0:
        raise EventError(f"mission item {cmd}: negative time {x} µs", field=5)
    _check_limits(cmd, x, (p1, p2, p3, p4))
    if cmd == MAV_CMD_USER_1:
        return AttitudeStep(x, math.radians(p1), math.radians(p2), math.radians(p3))
    if cmd == MAV_CMD_USER_2:
        count = round(p3)
        if count < 1 or p2 <= 0 or p4 < 0:
            raise EventError(
                f"roll pulses at {x} µs: count {p3} (>= 1), width {p2} s (> 0), gap {p4} s (>= 0)"
            )
        return RollPulses(x, math.radians(p1), _us(p2), count, _us(p4), z >= 0.5)
    if cmd == MAV_CMD_USER_3:
        return AdaptationSwitch(x, p1 >= 0.5)
    if cmd == MAV_CMD_USER_4:
        return HeightStep(x, p1)
    raise EventError(
        f"mission item command {cmd} is not a controller event "
        f"(allowed: {MAV_CMD_USER_1}..{MAV_CMD_USER_4})"
    )

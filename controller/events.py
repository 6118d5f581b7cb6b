"""Controller events of a mission, and their encoding as MAVLink mission items.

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
in seconds as float32 and are rounded to whole microseconds on decoding.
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
    """A mission item that is not a valid controller event."""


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
        raise EventError(f"mission item {cmd}: negative time {x} µs")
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

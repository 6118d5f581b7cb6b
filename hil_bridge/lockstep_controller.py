"""The vehicle's end of the PX4 lockstep protocol (``ControllerEnd``; the plant's end and the
protocol: ``hil_bridge.lockstep``).

``poll`` returns each distinct sensor ``time_usec`` once,
in order (``poll_newest``: the newest of those queued, the older ones skipped, for a plant
in real time); a repeated one is counted (``duplicate_sensor``) and, when it repeats the frame
last answered, answered again with the very reply sent (``repeated_answers``: the plant
re-sent it because that reply was lost); an older one is counted (``stale_sensor``); neither
is returned. ``answer`` sends exactly one actuator frame per
sensor frame returned (a second answer, or one for another time, is a programming error and
raises). Until sensor data flows it sends a HEARTBEAT every 0.5 s, as PX4 does, so a UDP
server learns its address. A reset (``fields_updated`` bit 31) or a new peer starts the
sequence again.
"""

from __future__ import annotations

import time
from collections import deque
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.lockstep import MAX_DRAIN, OTHER_MAX
from hil_bridge.records import (
    FIELDS_RESET,
    ActuatorFrame,
    GpsFrame,
    GroundTruthFrame,
    SensorFrame,
)

PROBE_EVERY = 64  # poll_newest: look for a queue of sensor frames at least this often
_perf_ns = time.perf_counter_ns


class ControllerEnd:
    """The vehicle's end of the HIL link (see the module docstring).

    link : a ``MavLink`` (sysid 1, compid 1 by convention).
    heartbeat : message sent every ``heartbeat_interval_s`` until the first sensor frame
        (default: a HEARTBEAT of a quadrotor, generic autopilot); None sends nothing.
    """

    def __init__(
        self,
        link: Any,
        heartbeat: Any = "default",
        heartbeat_interval_s: float = 0.5,
    ):
        self.link = link
        if isinstance(heartbeat, str) and heartbeat == "default":
            heartbeat = mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0,
                mavlink.MAV_STATE_BOOT, 3,
            )  # fmt: skip
        self._hello = heartbeat
        self._hello_ns = int(heartbeat_interval_s * 1e9)
        self._next_hello_ns = 0
        self.latest_truth: GroundTruthFrame | None = None
        self.latest_gps: GpsFrame | None = None
        self.other_sensors: dict[int, SensorFrame] = {}  # id != 0: not lockstep frames
        self.other_messages: deque[Any] = deque(maxlen=OTHER_MAX)
        self.last_t_us: int | None = None
        self.current: SensorFrame | None = None  # returned by poll, not yet answered
        self._pending: deque[SensorFrame] = deque()
        self._gen = link.generation
        self.sensor_flowing = False
        self._c = link.counters
        self._answered_t: int | None = None  # the last frame answered, and the reply sent
        self._answer: ActuatorFrame | Any = None
        self._answer_bytes: bytes | None = None
        self._behind = False  # poll_newest: the last look found older frames queued
        self._probe = 0  # poll_newest: polls left until the next look

    def _hello_due(self) -> None:
        now = _perf_ns()
        if now >= self._next_hello_ns:
            self._next_hello_ns = now + self._hello_ns
            self.link.send(self._hello)

    def _sort(self, items: list[Any]) -> None:
        c = self._c
        for item in items:
            kind = type(item)
            if kind is SensorFrame:
                if item.sensor_id != 0:
                    self.other_sensors[item.sensor_id] = item
                    continue
                t = item.t_us
                last = self.last_t_us
                if item.fields_updated & FIELDS_RESET:
                    last = None
                    self._pending.clear()
                if last is not None and t <= last:
                    if t == last:
                        c.duplicate_sensor += 1
                        if self.current is None and self._answered_t == t:
                            self._answer_again()
                    else:
                        c.stale_sensor += 1
                    continue
                self.last_t_us = t
                self._pending.append(item)
            elif kind is GroundTruthFrame:
                self.latest_truth = item
            elif kind is GpsFrame:
                self.latest_gps = item
            elif kind is ActuatorFrame:
                c.unexpected_msgid += 1
            else:
                self.other_messages.append(item)

    def poll(self, timeout_s: float, latest_only: bool = False) -> SensorFrame | None:
        """The next new sensor frame (each distinct ``time_usec`` once), waiting at most
        ``timeout_s``; the previous one must have been answered.

        latest_only : real-time use: take everything already received and return only the
            newest sensor frame; the older ones are never answered (``skipped_sensor``).
        """
        s = self._next(timeout_s)
        if latest_only and s is not None:
            s = self._newest(s)
        return s

    def poll_newest(self, timeout_s: float) -> SensorFrame | None:
        """``poll`` for a vehicle that may fall behind a plant that does not wait for it (real
        time): when sensor frames are queued behind the one due, the newest is returned and
        the older ones are never answered (``skipped_sensor``), so a late vehicle answers
        the present, not a backlog. Looking for a queue costs a read: it is done on every
        poll while the last look found one (or frames are already pending), else on every
        ``PROBE_EVERY``-th poll. A lockstep plant sends the next tick only after our answer,
        so there nothing is ever skipped and the flight is the same bit for bit."""
        s = self._next(timeout_s)
        if s is None:
            return None
        self._probe -= 1
        if self._behind or self._pending or self._probe <= 0:
            self._probe = PROBE_EVERY
            skipped = self._c.skipped_sensor
            s = self._newest(s)
            self._behind = self._c.skipped_sensor != skipped
        return s

    def _newest(self, s: SensorFrame) -> SensorFrame:
        link = self.link
        pending = self._pending
        for _ in range(MAX_DRAIN):
            items = link.recv(0.0)
            if items:
                self._sort(items)
            elif not link.had_data:
                break
        if pending:
            self._c.skipped_sensor += len(pending)
            s = pending.pop()
            pending.clear()
            self.current = s
        return s

    def _next(self, timeout_s: float) -> SensorFrame | None:
        if self.current is not None:
            raise RuntimeError(
                f"ControllerEnd.poll: the sensor frame at time_usec {self.current.t_us} has "
                "not been answered (answer every sensor frame exactly once)"
            )
        pending = self._pending
        if not pending and self.sensor_flowing:
            # the lockstep case: one new id-0 sensor frame in one read
            link = self.link
            start = _perf_ns() if timeout_s > 0 else 0
            items = link.recv(timeout_s)
            if link.generation != self._gen:
                self._new_peer()
            elif len(items) == 1:
                s = items[0]
                if (
                    type(s) is SensorFrame
                    and s.sensor_id == 0
                    and not s.fields_updated & FIELDS_RESET
                    and (self.last_t_us is None or s.t_us > self.last_t_us)
                ):
                    self.last_t_us = s.t_us
                    self.current = s
                    return s
            if items:
                self._sort(items)
            # what is left of the timeout for the general loop below
            if timeout_s > 0:
                timeout_s = (
                    max(0.0, timeout_s - (_perf_ns() - start) / 1e9) if link.had_data else 0.0
                )
        if not pending:
            link = self.link
            end = _perf_ns() + int(timeout_s * 1e9) if timeout_s > 0 else 0
            wait = timeout_s
            spins = 0
            while True:
                hello = self._hello is not None and not self.sensor_flowing
                if hello:
                    self._hello_due()
                    if end:
                        wait = min(wait, max(1e-6, (self._next_hello_ns - _perf_ns()) / 1e9))
                items = link.recv(wait)
                if link.generation != self._gen:
                    self._new_peer()
                if items:
                    self._sort(items)
                    if pending:
                        break
                if items or link.had_data:
                    spins += 1
                    if (end and _perf_ns() >= end) or (not end and spins > MAX_DRAIN):
                        return None
                    wait = 0.0
                    continue
                if not end:
                    return None
                left = (end - _perf_ns()) / 1e9
                if left <= 0:
                    return None
                wait = left
        s = pending.popleft()
        self.current = s
        self.sensor_flowing = True
        return s

    def _new_peer(self) -> None:
        self._gen = self.link.generation
        self._answered_t = None
        self.last_t_us = None
        self._pending.clear()
        self.current = None
        self.sensor_flowing = False
        self._next_hello_ns = 0

    def answer(self, act: ActuatorFrame) -> bool:
        """Send the answer to the sensor frame ``poll`` returned (same ``t_us``)."""
        cur = self.current
        if cur is None:
            raise RuntimeError("ControllerEnd.answer: no sensor frame to answer (poll first)")
        if act.t_us != cur.t_us:
            raise ValueError(
                f"ControllerEnd.answer: actuator time_usec {act.t_us} does not answer the "
                f"sensor frame at {cur.t_us}"
            )
        self.current = None
        self._c.sensors_answered += 1
        link = self.link
        self._answered_t, self._answer = cur.t_us, act
        if type(act) is ActuatorFrame:
            frame = link.encoder.actuator(act)
            self._answer_bytes = frame if link.signing is None else None
            return link.send_frame(frame)
        self._answer_bytes = None
        return link.send(act)

    def _answer_again(self) -> None:
        """The plant sent the frame last answered again (that reply was lost): the same
        reply again, the very bytes (signed: the same record, signed anew)."""
        self._c.repeated_answers += 1
        link = self.link
        if self._answer_bytes is not None:
            link.send_frame(self._answer_bytes)
        else:
            link.send(self._answer)

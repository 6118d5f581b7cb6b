"""The ground link's periodic messages: when each stream is due (``Streams``) and the builders
of the streams that need nothing but the telemetry (``stream_messages``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from controller.core.vehicle_api import VehicleTelemetry
from controller.vehicle import ground_link_streams as gs
from controller.vehicle import ground_link_telemetry as tm

_INF = math.inf


class Streams:
    """Periodic messages: message id -> rate [Hz] (0 = only on request) and next due time.

    The streams start ``STAGGER_S`` apart, so that the 50 Hz group is spread over successive
    ``service()`` calls instead of landing in one. A stream of several messages (``parts``:
    NAMED_VALUE_FLOAT has one per estimate) sends one of them per occurrence, at ``parts``
    times its rate, so each message still goes out at the stream's rate.
    """

    STAGGER_S = 1e-3

    def __init__(self, rates_hz: Mapping[int, float], parts: Mapping[int, int]) -> None:
        self._default = dict(rates_hz)
        self._rate: dict[int, float] = dict(rates_hz)
        self._parts = dict(parts)
        self._due: dict[int, float] = {msg_id: -_INF for msg_id in rates_hz}
        self._started = False

    def _start(self, now_s: float) -> None:
        self._started = True
        for k, (msg_id, hz) in enumerate(self._rate.items()):
            self._due[msg_id] = now_s + k * self.STAGGER_S if hz > 0 else _INF

    def __contains__(self, msg_id: int) -> bool:
        return msg_id in self._rate

    def rate_hz(self, msg_id: int) -> float | None:
        return self._rate.get(msg_id)

    def set_rate(self, msg_id: int, hz: float, now_s: float) -> None:
        self._rate[msg_id] = hz
        self._due[msg_id] = now_s if hz > 0 else _INF

    def reset_rate(self, msg_id: int, now_s: float) -> None:
        self.set_rate(msg_id, self._default[msg_id], now_s)

    def take_due(self, now_s: float) -> list[int]:
        """Ids due at ``now_s``, each then due one period on. After a stall of the loop a
        stream that missed a whole period is not sent at once but at the next time of its
        own phase, so the streams stay staggered (no burst after a stall)."""
        if not self._started:
            self._start(now_s)
        out = []
        for msg_id, due in self._due.items():
            if now_s >= due:
                period = 1.0 / (self._rate[msg_id] * self._parts.get(msg_id, 1))
                nxt = due + period
                if nxt <= now_s:
                    self._due[msg_id] = due + period * (math.floor((now_s - due) / period) + 1)
                    continue
                out.append(msg_id)
                self._due[msg_id] = nxt
        return out

    def next_due(self) -> float:
        return min(self._due.values(), default=_INF)


def stream_messages(msg_id: int, tel: VehicleTelemetry, position: gs.HomeTracker) -> list:
    """The messages of stream ``msg_id`` from the telemetry (and the home position); the
    link's own streams (HEARTBEAT, SYS_STATUS) are built by the link."""
    if msg_id == tm.NAMED_VALUE_FLOAT:
        return tm.named_estimates(tel)
    builder = gs.BUILDERS.get(msg_id)
    if builder is not None:
        msg = builder(tel, position)
        return [] if msg is None else [msg]
    builder = gs.SIMPLE_BUILDERS.get(msg_id)
    if builder is not None:
        msg = builder(tel)
        return [] if msg is None else [msg]
    if msg_id == tm.AUTOPILOT_VERSION:
        return [tm.autopilot_version()]
    msg = _BUILDERS[msg_id](tel)
    return [] if msg is None else [msg]


_BUILDERS = {
    tm.EXTENDED_SYS_STATE: tm.extended_sys_state,
    tm.ATTITUDE: tm.attitude,
    tm.ATTITUDE_QUATERNION: tm.attitude_quaternion,
    tm.ATTITUDE_TARGET: tm.attitude_target,
    tm.HIGHRES_IMU: tm.highres_imu,
    tm.NAMED_VALUE_INT: tm.named_adaptive,
    tm.MISSION_CURRENT: tm.mission_current,
}

"""The ground link's settings (``GroundLinkConfig``), each checked once with an error that
names it, the value and the rule; ``GroundLink(urls, vehicle, config)`` flies them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from controller.vehicle import ground_link_telemetry as tm


def _check_rate(name: str, hz: float) -> float:
    if not isinstance(hz, int | float) or isinstance(hz, bool) or not math.isfinite(hz) or hz < 0:
        raise ValueError(f"GroundLink {name}: {hz!r} must be a finite rate >= 0 Hz")
    if hz > 0 and 1.0 / hz < 1e-3:
        raise ValueError(f"GroundLink {name}: {hz} Hz is faster than the 1 kHz service loop")
    return float(hz)


def _check_positive(name: str, value: float) -> float:
    if not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"GroundLink {name}: {value!r} must be a finite number > 0")
    return float(value)


@dataclass(frozen=True)
class GroundLinkConfig:
    """How the ground link behaves.

    system_id, component_id : our MAVLink identity (1, 1: the autopilot).
    heartbeat_hz : HEARTBEAT rate (>= 1 Hz for MAVSDK; faster speeds up its discovery).
    stream_hz : {message id: rate Hz} overriding ``ground_link_telemetry.DEFAULT_RATES_HZ``.
    state_poll_hz : how often the vehicle's state is sampled for mode/armed changes,
        MISSION_ITEM_REACHED and set-point loss, whatever the streams' rates.
    offboard_timeout_s : set-point loss delay in OFFBOARD before HOLD (PX4 COM_OF_LOSS_T).
    command_dedupe_s : window in which an identical command is a retransmitted copy.
    mission_item_timeout_s, mission_retries : mission upload: time to wait for each item
        and how many times it is requested again before the upload is abandoned.
    max_mission_items : largest mission accepted (larger: MISSION_ACK NO_SPACE).
    params_per_service : PARAM_VALUEs sent per ``service()`` call while a list is streamed.
    home : the start point for HOME_POSITION (default: PX4 SITL's home, the plant's origin).
    tlog_path : log every frame of the ground links to this tlog (stamped with the
        simulation time given by ``log_time_us``); the second link to ``NAME-1.tlog`` ...
    signing_key : MAVLink 2 secret key (32 bytes, 64 hex digits or a key file, as
        ``hil_bridge.load_key``): sign everything sent, drop (and count) unsigned or badly
        signed frames (MAVSDK cannot sign; QGC and MAVProxy can).
    """

    system_id: int = 1
    component_id: int = 1
    heartbeat_hz: float = tm.DEFAULT_RATES_HZ[tm.HEARTBEAT]
    stream_hz: Mapping[int, float] | None = None
    state_poll_hz: float = 50.0
    offboard_timeout_s: float = 0.5
    command_dedupe_s: float = 2.0
    mission_item_timeout_s: float = 0.25
    mission_retries: int = 5
    max_mission_items: int = 1000
    params_per_service: int = 8
    home: tm.Home = tm.DEFAULT_HOME
    signing_key: bytes | None = None
    tlog_path: str | None = None
    rates_hz: dict[int, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name, ident in (("system_id", self.system_id), ("component_id", self.component_id)):
            if not isinstance(ident, int) or not 1 <= ident <= 255:
                raise ValueError(f"GroundLink {name}: {ident!r} must be an integer in 1..255")
        rates = dict(tm.DEFAULT_RATES_HZ)
        rates[tm.HEARTBEAT] = _check_rate("heartbeat_hz", self.heartbeat_hz)
        if rates[tm.HEARTBEAT] < 1.0:
            raise ValueError(
                f"GroundLink heartbeat_hz: {self.heartbeat_hz} Hz; MAVSDK drops a vehicle "
                "after 3 s without HEARTBEAT, use >= 1 Hz"
            )
        for msg_id, hz in (self.stream_hz or {}).items():
            if msg_id not in tm.STREAM_NAMES:
                raise ValueError(
                    f"GroundLink stream_hz: message id {msg_id!r} is not a stream; "
                    f"streams: {tm.STREAM_NAMES}"
                )
            rates[msg_id] = _check_rate(f"stream_hz[{tm.STREAM_NAMES[msg_id]}]", hz)
        object.__setattr__(self, "rates_hz", rates)
        _check_positive("state_poll_hz", self.state_poll_hz)
        for name in ("mission_retries", "max_mission_items", "params_per_service"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"GroundLink {name}: {value!r} must be an integer >= 1")
        if self.max_mission_items > 65535:
            raise ValueError(f"GroundLink max_mission_items: {self.max_mission_items} > 65535")
        for name in ("offboard_timeout_s", "command_dedupe_s", "mission_item_timeout_s"):
            _check_positive(name, getattr(self, name))

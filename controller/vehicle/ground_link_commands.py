"""COMMAND_LONG / COMMAND_INT: every command gets a COMMAND_ACK addressed to its sender.

Handled: ARM_DISARM (400), DO_SET_MODE (176, decoded from param2 = PX4 main mode and
param3 = sub mode only: MAVSDK's param1 depends on what it believes about the armed state),
MISSION_START (300), DO_SET_MISSION_CURRENT (224), MAV_CMD_USER_3 (31012, adaptation on/off
with param1 = 1/0, as the mission event), SET_MESSAGE_INTERVAL (511), GET_MESSAGE_INTERVAL
(510), REQUEST_MESSAGE (512), REQUEST_AUTOPILOT_CAPABILITIES (520), GET_HOME_POSITION
(410). Anything else is UNSUPPORTED. Unused parameters arrive as NaN (MAVSDK); a parameter
that is used and NaN or out of range gives DENIED and a STATUSTEXT naming it.

Retransmissions: MAVSDK re-sends an unanswered command up to 3 more times, identical
(``confirmation`` unchanged; QGC increments it, and COMMAND_INT has none). A command from
the same sender with the same id and the same parameters within ``dedupe_s`` of the first
copy is re-ACKed with the first result and not executed again; a command with the same id
and other parameters (arm then disarm) replaces the remembered one. Queries (510, 512, 520)
are always answered again: their only effect is to send data.

The window (default 2 s: MAVSDK's copies come 0.5, 1.0 and 1.5 s after the first) is the
one thing that tells a copy from a new request, since MAVSDK's copies are identical. So the
same command deliberately repeated inside it (arming again 1 s after the core disarmed
itself) is taken for a copy and answered with the first result without being executed.
"""

from __future__ import annotations

import math
import struct
from typing import ClassVar, NamedTuple

from pymavlink.dialects.v20 import common as mav

from controller.core.vehicle_api import MODE_MISSION, MODE_OFFBOARD, FlightMode
from controller.law.events import MAV_CMD_USER_3
from controller.vehicle import ground_link_telemetry as tm

ACCEPTED = mav.MAV_RESULT_ACCEPTED
DENIED = mav.MAV_RESULT_DENIED
UNSUPPORTED = mav.MAV_RESULT_UNSUPPORTED
FAILED = mav.MAV_RESULT_FAILED

CMD_ARM_DISARM = mav.MAV_CMD_COMPONENT_ARM_DISARM  # 400
CMD_DO_SET_MODE = mav.MAV_CMD_DO_SET_MODE  # 176
CMD_MISSION_START = mav.MAV_CMD_MISSION_START  # 300
CMD_SET_MISSION_CURRENT = mav.MAV_CMD_DO_SET_MISSION_CURRENT  # 224
CMD_GET_MESSAGE_INTERVAL = mav.MAV_CMD_GET_MESSAGE_INTERVAL  # 510
CMD_SET_MESSAGE_INTERVAL = mav.MAV_CMD_SET_MESSAGE_INTERVAL  # 511
CMD_REQUEST_MESSAGE = mav.MAV_CMD_REQUEST_MESSAGE  # 512
CMD_REQUEST_CAPABILITIES = mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES  # 520
CMD_GET_HOME_POSITION = mav.MAV_CMD_GET_HOME_POSITION  # 410 (MAVProxy asks every 2 s)
CMD_ADAPTATION = MAV_CMD_USER_3  # 31012
QUERIES = frozenset({CMD_GET_MESSAGE_INTERVAL, CMD_REQUEST_MESSAGE, CMD_REQUEST_CAPABILITIES,
                     CMD_GET_HOME_POSITION})
PX4_MAIN_MODES = range(1, 9)  # MANUAL .. RATTITUDE (vehicle_api PX4_MAIN_*)
MIN_INTERVAL_US = 1000  # service() runs at 1 kHz: no stream can go faster

_PARAMS = struct.Struct("<7f")


class Command(NamedTuple):
    """One command as received; ``params`` p1..p7 (COMMAND_INT: x, y as p5, p6)."""

    link: int
    src: tuple[int, int]
    command: int
    params: tuple[float, float, float, float, float, float, float]
    key: bytes  # the parameters' bit pattern (NaN == NaN), for retransmission detection


class _Seen(NamedTuple):
    key: bytes
    result: int
    t_s: float


def whole(value: float, lo: int, hi: int) -> int | None:
    """``value`` as an int if it is a whole number in [lo, hi], else None (NaN included)."""
    if not math.isfinite(value) or value != int(value) or not lo <= value <= hi:
        return None
    return int(value)


class CommandHandler:
    """Executes commands on the vehicle through its GroundLink ``gl``."""

    def __init__(self, gl, *, dedupe_s: float) -> None:
        self._gl = gl
        self._dedupe_s = dedupe_s
        self._seen: dict[tuple[int, int, int, int], _Seen] = {}

    # --- entry points ---------------------------------------------------------------
    def on_command_long(self, link: int, msg, now_s: float) -> None:
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._handle(link, msg, p, _PARAMS.pack(*p), now_s)

    def on_command_int(self, link: int, msg, now_s: float) -> None:
        p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
        key = _PARAMS.pack(msg.param1, msg.param2, msg.param3, msg.param4, 0.0, 0.0, msg.z)
        key += struct.pack("<iiB", msg.x, msg.y, msg.frame)
        self._handle(link, msg, p, key, now_s)

    def _handle(self, link: int, msg, params, key: bytes, now_s: float) -> None:
        gl = self._gl
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        cmd = Command(link, src, msg.command, params, key)
        gl.c.commands += 1
        ident = (link, src[0], src[1], cmd.command)
        if cmd.command not in QUERIES:
            seen = self._seen.get(ident)
            if seen is not None and seen.key == key and now_s - seen.t_s <= self._dedupe_s:
                gl.c.commands_duplicate += 1
                self._ack(cmd, seen.result)
                return
        result, reason, after = self._execute(cmd, now_s)
        if cmd.command not in QUERIES:
            self._seen[ident] = _Seen(key, result, now_s)
            if len(self._seen) > 256:
                self._forget(now_s)
        if result == UNSUPPORTED:
            gl.c.commands_unsupported += 1
        elif result != ACCEPTED:
            gl.c.commands_refused += 1
            gl.warn(f"command {cmd.command} refused: {reason}", cause=f"command {cmd.command}")
        self._ack(cmd, result)
        if after is not None:
            after()

    def _forget(self, now_s: float) -> None:
        self._seen = {k: v for k, v in self._seen.items() if now_s - v.t_s <= self._dedupe_s}

    def _ack(self, cmd: Command, result: int) -> None:
        self._gl.send_to(
            cmd.link,
            mav.MAVLink_command_ack_message(cmd.command, result, 0, 0, cmd.src[0], cmd.src[1]),
        )

    # --- the commands ---------------------------------------------------------------
    def _execute(self, cmd: Command, now_s: float):
        """-> (MAV_RESULT, reason when refused, action to run after the ACK or None)."""
        handler = self._HANDLERS.get(cmd.command)
        if handler is None:
            return UNSUPPORTED, "", None
        return handler(self, cmd, now_s)

    def _result(self, outcome, changed_state: bool = True):
        if outcome.accepted:
            return ACCEPTED, "", (self._gl.state_changed if changed_state else None)
        return DENIED, outcome.reason or "refused by the vehicle", None

    def _arm_disarm(self, cmd: Command, now_s: float):
        p1 = cmd.params[0]
        if p1 == 1.0:
            return self._result(self._gl.vehicle.arm())
        if p1 == 0.0:
            return self._result(self._gl.vehicle.disarm())
        return DENIED, f"ARM_DISARM param1 {p1} must be 1 (arm) or 0 (disarm)", None

    def _adaptation(self, cmd: Command, now_s: float):
        p1 = cmd.params[0]
        if p1 not in (0.0, 1.0):
            return DENIED, f"adaptation param1 {p1} must be 1 (on) or 0 (off)", None
        return self._result(self._gl.vehicle.set_adaptation(p1 == 1.0))

    def _set_mode(self, cmd: Command, now_s: float):
        _, p2, p3 = cmd.params[:3]
        main = whole(p2, PX4_MAIN_MODES.start, PX4_MAIN_MODES.stop - 1)
        if main is None:
            return DENIED, f"DO_SET_MODE param2 (PX4 main mode) {p2} is not 1..8", None
        sub = 0 if math.isnan(p3) else whole(p3, 0, 255)
        if sub is None:
            return DENIED, f"DO_SET_MODE param3 (PX4 sub mode) {p3} is not 0..255", None
        mode = FlightMode(main, sub)
        if mode == MODE_OFFBOARD and not self._gl.offboard.recent(now_s):
            return DENIED, (
                "OFFBOARD needs a SET_ATTITUDE_TARGET stream "
                f"(none in the last {self._gl.offboard.timeout_s:g} s)"
            ), None
        return self._result(self._gl.vehicle.set_mode(mode))

    def _mission_start(self, cmd: Command, now_s: float):
        gl = self._gl
        count = gl.telemetry().mission_count
        if count == 0:
            return DENIED, "MISSION_START: no mission loaded", None
        p1 = cmd.params[0]
        if not math.isnan(p1):
            first = whole(p1, 0, count - 1)
            if first is None:
                return DENIED, f"MISSION_START first item {p1} is not 0..{count - 1}", None
            why = gl.mission.set_current(first)
            if why:
                return DENIED, why, None
        return self._result(gl.vehicle.set_mode(MODE_MISSION))

    def _set_mission_current(self, cmd: Command, now_s: float):
        p1 = cmd.params[0]
        if p1 == -1.0:
            return ACCEPTED, "", None  # "no change" (param2 reset has nothing to reset here)
        seq = whole(p1, 0, 65535)
        if seq is None:
            return DENIED, f"DO_SET_MISSION_CURRENT param1 {p1} is not an item number", None
        why = self._gl.mission.set_current(seq)
        return (DENIED, why, None) if why else (ACCEPTED, "", None)

    def _message_id(self, value: float) -> int | None:
        return whole(value, 0, 0xFFFFFF)

    def _set_message_interval(self, cmd: Command, now_s: float):
        p1, p2 = cmd.params[:2]
        msg_id = self._message_id(p1)
        streams = self._gl.streams
        if msg_id is None or msg_id not in streams:
            known = ", ".join(f"{i} {n}" for i, n in tm.STREAM_NAMES.items())
            return DENIED, f"SET_MESSAGE_INTERVAL: message {p1} is not a stream ({known})", None
        if not math.isfinite(p2) or p2 != int(p2) or (0 < p2 < MIN_INTERVAL_US) or p2 < -1:
            return DENIED, (
                f"SET_MESSAGE_INTERVAL {tm.STREAM_NAMES[msg_id]}: interval {p2} µs "
                f"(-1 off, 0 default, >= {MIN_INTERVAL_US})"
            ), None
        if p2 == -1:
            streams.set_rate(msg_id, 0.0, now_s)
        elif p2 == 0:
            streams.reset_rate(msg_id, now_s)
        else:
            streams.set_rate(msg_id, 1e6 / p2, now_s)
        return ACCEPTED, "", None

    def _get_message_interval(self, cmd: Command, now_s: float):
        msg_id = self._message_id(cmd.params[0])
        if msg_id is None:
            return DENIED, f"GET_MESSAGE_INTERVAL: message {cmd.params[0]} is not an id", None
        rate = self._gl.streams.rate_hz(msg_id)
        if rate is None:
            interval = 0  # not available
        elif rate == 0.0:
            interval = -1
        else:
            interval = round(1e6 / rate)
        gl = self._gl
        return ACCEPTED, "", lambda: gl.send_to(
            cmd.link, mav.MAVLink_message_interval_message(msg_id, interval)
        )

    def _request_message(self, cmd: Command, now_s: float):
        msg_id = self._message_id(cmd.params[0])
        if msg_id is None or msg_id not in self._gl.streams:
            known = ", ".join(f"{i} {n}" for i, n in tm.STREAM_NAMES.items())
            return DENIED, f"REQUEST_MESSAGE {cmd.params[0]}: not available ({known})", None
        gl = self._gl
        return ACCEPTED, "", lambda: gl.send_stream(msg_id, cmd.link)

    def _request_capabilities(self, cmd: Command, now_s: float):
        gl = self._gl
        return ACCEPTED, "", lambda: gl.send_stream(tm.AUTOPILOT_VERSION, cmd.link)

    def _get_home_position(self, cmd: Command, now_s: float):
        gl = self._gl
        return ACCEPTED, "", lambda: gl.send_stream(tm.HOME_POSITION, cmd.link)

    _HANDLERS: ClassVar[dict] = {
        CMD_GET_HOME_POSITION: _get_home_position,
        CMD_ARM_DISARM: _arm_disarm,
        CMD_ADAPTATION: _adaptation,
        CMD_DO_SET_MODE: _set_mode,
        CMD_MISSION_START: _mission_start,
        CMD_SET_MISSION_CURRENT: _set_mission_current,
        CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
        CMD_GET_MESSAGE_INTERVAL: _get_message_interval,
        CMD_REQUEST_MESSAGE: _request_message,
        CMD_REQUEST_CAPABILITIES: _request_capabilities,
    }

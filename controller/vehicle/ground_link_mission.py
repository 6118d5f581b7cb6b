"""The MAVLink mission protocol carrying the controller events of a mission.

Upload (ground -> vehicle): MISSION_COUNT, then the vehicle asks for each item with
MISSION_REQUEST_INT (re-asking after ``item_timeout_s``, up to ``retries`` times, then
giving up with MISSION_ACK OPERATION_CANCELLED), the ground answers MISSION_ITEM_INT (or
the float MISSION_ITEM), and the vehicle closes with MISSION_ACK. Each item is checked as it
arrives and decoded by ``controller.law.events``; the first bad one ends the upload with the
MISSION_ACK error that names it (UNSUPPORTED_FRAME, UNSUPPORTED command, INVALID_PARAMn,
INVALID_PARAM5_X for a time that is negative or earlier than the item before) plus a
STATUSTEXT saying why, and the vehicle's mission is left as it was.

Download (MISSION_REQUEST_LIST / MISSION_REQUEST_INT), MISSION_CLEAR_ALL and
MISSION_SET_CURRENT are answered at once; the download gives the mission the vehicle holds,
whether it came from the mission file or an upload. Only the MISSION type is held: fence and rally
lists are empty (their download gives a count of 0; uploads are UNSUPPORTED).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mav

from controller.law.events import (
    INT32_MAX,
    MAV_CMD_USER_1,
    MAV_CMD_USER_2,
    MAV_CMD_USER_3,
    MAV_CMD_USER_4,
    MAV_FRAME_MISSION,
    ControllerEvent,
    EventError,
    MissionItemFields,
    decode_event,
    encode_event,
)

TYPE_MISSION = mav.MAV_MISSION_TYPE_MISSION
TYPE_ALL = mav.MAV_MISSION_TYPE_ALL
ACCEPTED = mav.MAV_MISSION_ACCEPTED
_INVALID_PARAM = {
    1: mav.MAV_MISSION_INVALID_PARAM1,
    2: mav.MAV_MISSION_INVALID_PARAM2,
    3: mav.MAV_MISSION_INVALID_PARAM3,
    4: mav.MAV_MISSION_INVALID_PARAM4,
    5: mav.MAV_MISSION_INVALID_PARAM5_X,
    7: mav.MAV_MISSION_INVALID_PARAM7,
}
# Fields each event command uses: param1..4 (1..4) and z (7). Unused fields are ignored
# whatever they hold (QGC sends NaN there).
_USED = {
    MAV_CMD_USER_1: (1, 2, 3),
    MAV_CMD_USER_2: (1, 2, 3, 4, 7),
    MAV_CMD_USER_3: (1,),
    MAV_CMD_USER_4: (1,),
}
_COMMAND_NAMES = {
    MAV_CMD_USER_1: "attitude step",
    MAV_CMD_USER_2: "roll pulses",
    MAV_CMD_USER_3: "adaptation switch",
    MAV_CMD_USER_4: "height step",
}


class ItemError(ValueError):
    """A mission item that is not a valid controller event; ``code`` is the MAV_MISSION_RESULT."""

    def __init__(self, code: int, text: str) -> None:
        super().__init__(text)
        self.code = code


def check_item(
    seq: int, frame: int, command: int, params: tuple[float, float, float, float],
    x: float, z: float, previous_t_us: int,
) -> ControllerEvent:
    """One uploaded item -> its controller event, or ItemError with the MAV_MISSION code."""
    if frame != MAV_FRAME_MISSION:
        raise ItemError(
            mav.MAV_MISSION_UNSUPPORTED_FRAME,
            f"item {seq}: frame {frame} unsupported (controller events use "
            f"MAV_FRAME_MISSION = {MAV_FRAME_MISSION})",
        )
    used = _USED.get(command)
    if used is None:
        raise ItemError(
            mav.MAV_MISSION_UNSUPPORTED,
            f"item {seq}: command {command} is not a controller event "
            f"(allowed {MAV_CMD_USER_1}..{MAV_CMD_USER_4})",
        )
    what = f"item {seq} ({_COMMAND_NAMES[command]})"
    values = {1: params[0], 2: params[1], 3: params[2], 4: params[3], 7: z}
    for k in used:
        if not math.isfinite(values[k]):
            raise ItemError(_INVALID_PARAM[k], f"{what}: {_field(k)} is {values[k]}, not finite")
    if not math.isfinite(x) or x < 0 or x > INT32_MAX:
        raise ItemError(
            _INVALID_PARAM[5], f"{what}: time x = {x} µs outside 0..{INT32_MAX} µs"
        )
    t_us = round(x)
    if t_us < previous_t_us:
        raise ItemError(
            _INVALID_PARAM[5],
            f"{what}: time {t_us} µs is before the previous item's {previous_t_us} µs "
            "(items must be in time order)",
        )
    p1, p2, p3, p4 = params
    if command == MAV_CMD_USER_2:
        if p2 <= 0:
            raise ItemError(_INVALID_PARAM[2], f"{what}: width {p2} s must be > 0")
        if p3 < 1 or p3 != int(p3):
            raise ItemError(_INVALID_PARAM[3], f"{what}: count {p3} must be a whole number >= 1")
        if p4 < 0:
            raise ItemError(_INVALID_PARAM[4], f"{what}: gap {p4} s must be >= 0")
        if z not in (0.0, 1.0):
            raise ItemError(_INVALID_PARAM[7], f"{what}: alternate (z) {z} must be 0 or 1")
    elif command == MAV_CMD_USER_3 and p1 not in (0.0, 1.0):
        raise ItemError(_INVALID_PARAM[1], f"{what}: enabled (param1) {p1} must be 0 or 1")
    elif command == MAV_CMD_USER_4 and p1 < 0:
        raise ItemError(_INVALID_PARAM[1], f"{what}: height {p1} m must be >= 0")
    clean = [0.0, 0.0, 0.0, 0.0, 0.0]  # unused fields do not reach the decoder
    for k in used:
        clean[k - 1 if k <= 4 else 4] = values[k]
    try:
        return decode_event(
            MissionItemFields(command, clean[0], clean[1], clean[2], clean[3], t_us, 0, clean[4])
        )
    except EventError as exc:
        code = _INVALID_PARAM.get(exc.field, mav.MAV_MISSION_INVALID)
        raise ItemError(code, f"item {seq}: {exc}") from None


def _field(k: int) -> str:
    return "z" if k == 7 else f"param{k}"


@dataclass
class _Upload:
    link: int
    peer: tuple[int, int]
    count: int
    deadline_s: float
    requests: int = 1  # MISSION_REQUEST_INT sent for the current item
    events: list[ControllerEvent] = field(default_factory=list)
    current_flag: int | None = None  # seq of the item uploaded with current=1


class MissionProtocol:
    """Mission transfers of every ground link; ``gl`` is the owning GroundLink."""

    def __init__(self, gl, *, item_timeout_s: float, retries: int, max_items: int) -> None:
        self._gl = gl
        self._timeout_s = item_timeout_s
        self._retries = retries
        self._max_items = max_items
        self._upload: _Upload | None = None

    # --- timing ---------------------------------------------------------------------
    @property
    def deadline_s(self) -> float:
        return self._upload.deadline_s if self._upload is not None else math.inf

    def on_timer(self, now_s: float) -> None:
        up = self._upload
        if up is None or now_s < up.deadline_s:
            return
        seq = len(up.events)
        if up.requests > self._retries:
            self._upload = None
            self._gl.c.mission_rejected += 1
            self._ack(up.link, up.peer, mav.MAV_MISSION_OPERATION_CANCELLED)
            self._gl.warn(
                f"mission upload abandoned: no item {seq} after {up.requests} requests; "
                "mission unchanged"
            )
            return
        up.requests += 1
        up.deadline_s = now_s + self._timeout_s
        self._request(up, seq)

    # --- helpers --------------------------------------------------------------------
    def _ack(self, link: int, peer: tuple[int, int], code: int, mtype: int = TYPE_MISSION):
        self._gl.send_to(link, mav.MAVLink_mission_ack_message(peer[0], peer[1], code, mtype))

    def _request(self, up: _Upload, seq: int) -> None:
        msg = mav.MAVLink_mission_request_int_message(up.peer[0], up.peer[1], seq, TYPE_MISSION)
        self._gl.send_to(up.link, msg)

    def _reject(self, up: _Upload, code: int, text: str) -> None:
        self._upload = None
        self._gl.c.mission_rejected += 1
        self._ack(up.link, up.peer, code)
        self._gl.warn(f"mission upload refused: {text}")

    # --- upload ---------------------------------------------------------------------
    def on_count(self, link: int, msg, now_s: float) -> None:
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = msg.mission_type
        if mtype != TYPE_MISSION:
            self._ack(link, peer, mav.MAV_MISSION_UNSUPPORTED, mtype)
            return
        up = self._upload
        if up is not None and (up.link, up.peer) != (link, peer):
            self._ack(link, peer, mav.MAV_MISSION_DENIED)  # another peer is uploading
            self._gl.warn(f"mission upload from {peer[0]}/{peer[1]} refused: another is running")
            return
        self._upload = None
        if msg.count == 0:
            self._finish(link, peer, self._gl.vehicle.clear_mission())
            return
        if msg.count > self._max_items:
            self._gl.c.mission_rejected += 1
            self._ack(link, peer, mav.MAV_MISSION_NO_SPACE)
            self._gl.warn(f"mission of {msg.count} items refused: at most {self._max_items}")
            return
        self._gl.c.mission_uploads += 1
        self._upload = _Upload(link, peer, msg.count, now_s + self._timeout_s)
        self._request(self._upload, 0)

    def on_item(self, link: int, msg, now_s: float) -> None:
        """MISSION_ITEM_INT or MISSION_ITEM (float x: the time in µs as float32)."""
        up = self._upload
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if up is None or (up.link, up.peer) != (link, peer) or msg.mission_type != TYPE_MISSION:
            self._gl.c.unexpected += 1
            return
        expected = len(up.events)
        if msg.seq < expected:
            self._gl.c.mission_duplicates += 1  # an answer to a repeated request
            return
        if msg.seq > expected:
            self._gl.c.mission_duplicates += 1
            up.deadline_s = now_s + self._timeout_s
            self._request(up, expected)
            return
        previous = up.events[-1].t_us if up.events else 0
        try:
            event = check_item(
                msg.seq, msg.frame, msg.command,
                (msg.param1, msg.param2, msg.param3, msg.param4), msg.x, msg.z, previous,
            )
        except ItemError as exc:
            self._reject(up, exc.code, str(exc))
            return
        self._gl.c.mission_items_in += 1
        up.events.append(event)
        if msg.current:
            up.current_flag = msg.seq
        if len(up.events) < up.count:
            up.requests = 1
            up.deadline_s = now_s + self._timeout_s
            self._request(up, len(up.events))
            return
        self._upload = None
        vehicle = self._gl.vehicle
        result = vehicle.load_mission(list(up.events))
        if result.accepted and up.current_flag not in (None, 0):
            vehicle.set_mission_current(up.current_flag)  # uploaded with another item current
        self._finish(link, peer, result)
        if result.accepted:
            self._warn_past(up.events)

    def _warn_past(self, events: list[ControllerEvent]) -> None:
        """An upload during a flight whose items' times have passed: accepted, and a warning
        that they run at once (in MISSION mode) rather than at their times."""
        tel = self._gl.telemetry()
        t = tel.mission_t_us
        if t is None:
            return  # not flying: mission time starts at the next arming
        past = [i for i, ev in enumerate(events) if ev.t_us <= t and i >= tel.mission_current]
        if past:
            items = f"item {past[0]}" if len(past) == 1 else f"items {past[0]}..{past[-1]}"
            self._gl.warn(
                f"mission {items} at {events[past[0]].t_us * 1e-6:g} s"
                + (f"..{events[past[-1]].t_us * 1e-6:g} s" if len(past) > 1 else "")
                + f" already past (mission time {t * 1e-6:.2f} s): they run at once"
            )

    def _finish(self, link: int, peer: tuple[int, int], result) -> None:
        if result.accepted:
            self._ack(link, peer, ACCEPTED)
            self._gl.mission_changed()
        else:
            self._gl.c.mission_rejected += 1
            self._ack(link, peer, mav.MAV_MISSION_DENIED)
            self._gl.warn(f"mission refused by the vehicle: {result.reason or 'no reason given'}")

    def on_ack(self, link: int, msg) -> None:
        """A ground station's MISSION_ACK: the end of a download, or a cancelled upload."""
        up = self._upload
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if up is not None and (up.link, up.peer) == (link, peer):
            self._upload = None
            self._gl.c.mission_rejected += 1
            self._gl.warn(f"mission upload cancelled by {peer[0]}/{peer[1]} (type {msg.type})")

    # --- download, clear, current ---------------------------------------------------
    def on_request_list(self, link: int, msg) -> None:
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = msg.mission_type
        if mtype != TYPE_MISSION:
            self._gl.send_to(link, mav.MAVLink_mission_count_message(peer[0], peer[1], 0, mtype))
            return
        events = self._known_events()
        self._gl.send_to(
            link, mav.MAVLink_mission_count_message(peer[0], peer[1], len(events), mtype)
        )

    def on_request_item(self, link: int, msg, as_int: bool) -> None:
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        events = self._known_events()
        if msg.mission_type != TYPE_MISSION or not 0 <= msg.seq < len(events):
            self._ack(link, peer, mav.MAV_MISSION_INVALID_SEQUENCE, msg.mission_type)
            return
        f = encode_event(events[msg.seq])
        current = 1 if msg.seq == self._gl.telemetry().mission_current else 0
        cls = mav.MAVLink_mission_item_int_message if as_int else mav.MAVLink_mission_item_message
        x = f.x if as_int else float(f.x)
        y = f.y if as_int else float(f.y)
        self._gl.send_to(
            link,
            cls(peer[0], peer[1], msg.seq, MAV_FRAME_MISSION, f.command, current, 1,
                f.param1, f.param2, f.param3, f.param4, x, y, f.z, TYPE_MISSION),
        )

    def _known_events(self) -> list[ControllerEvent]:
        """The mission the vehicle holds, from the mission file or an upload alike."""
        return list(self._gl.vehicle.mission_events())

    def on_clear_all(self, link: int, msg) -> None:
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = msg.mission_type
        if mtype not in (TYPE_MISSION, TYPE_ALL):
            self._ack(link, peer, ACCEPTED, mtype)  # fence / rally: nothing held, nothing to clear
            return
        up = self._upload
        if up is not None:
            self._upload = None
            self._gl.warn("mission upload aborted by MISSION_CLEAR_ALL")
        self._finish(link, peer, self._gl.vehicle.clear_mission())

    def set_current(self, seq: int) -> str:
        """Skip to item ``seq``; returns "" when done, else why not (for ACK / STATUSTEXT)."""
        count = self._gl.telemetry().mission_count
        if not 0 <= seq < count:
            return f"mission item {seq} does not exist (mission has {count} items)"
        result = self._gl.vehicle.set_mission_current(seq)
        if not result.accepted:
            return result.reason or "refused by the vehicle"
        self._gl.mission_changed()
        return ""

    def on_set_current(self, link: int, msg) -> None:
        """MISSION_SET_CURRENT: answered by MISSION_CURRENT (the old seq when refused)."""
        why = self.set_current(msg.seq)
        if why:
            self._gl.warn(f"MISSION_SET_CURRENT {msg.seq}: {why}")
            self._gl.mission_changed()  # tell the sender the unchanged current item

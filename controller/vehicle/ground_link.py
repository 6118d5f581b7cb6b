"""The vehicle's MAVLink ground link: what MAVSDK, QGroundControl and MAVProxy talk to.

The vehicle process calls ``service(now_s)`` once per iteration of its 1 kHz loop, between
ticks, in the loop's thread. Each call reads every pending frame of every ground link,
handles it against the flight core (``controller.core.vehicle_api.VehicleControl``) and sends
what is due. It never blocks; when nothing is pending and nothing is due it costs one
non-blocking read per link (one ``poll`` call for all of them when the transports expose
``fileno()``) and a comparison: figures in ``controller.vehicle.ground_link_bench``.

Links are ``hil_bridge`` links (``MavLink(open_transport(url))``, architecture §4): any URL
the bridge accepts, ``udpout:127.0.0.1:14540`` towards MAVSDK (which listens there and
answers to our source port), ``udpin:`` to listen. A link serves one ground program: the
bridge locks it onto the first system id it hears.

Identity: system 1, component 1 (the autopilot), MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4,
flight modes in PX4's custom-mode layout, parameters byte-wise (notes/mavsdk.md).

What it does (each part in its own module):

* telemetry streams (``ground_link_telemetry``, ``ground_link_streams``) scheduled on
  ``now_s`` (wall clock: ground software lives on wall time), rates changeable by
  SET_MESSAGE_INTERVAL, single messages by REQUEST_MESSAGE; an extra HEARTBEAT right after
  an arm or mode change;
* commands with ACKs and retransmission de-duplication (``ground_link_commands``);
* the parameter protocol (``ground_link_params``), the mission protocol
  (``ground_link_mission``), offboard set points and their loss (``ground_link_offboard``);
* STATUSTEXT to every ground peer (``status_text``).

The ground link has no failsafe of its own: with every ground peer gone the vehicle keeps
flying. Only an OFFBOARD flight whose set points stop is switched to HOLD.

Its settings are a ``GroundLinkConfig`` (``ground_link_config``), its counters in
``ground_link_counters``, the streams' schedule and builders in ``ground_link_schedule``.
Over 400 lines on purpose: what is left is one loop turn (read, dispatch, scheduled work,
STATUSTEXT) over the state they share; split further it would pass that state around.
"""

from __future__ import annotations

import logging
import math
import select
import time
from collections.abc import Callable, Sequence
from typing import Any

from pymavlink.dialects.v20 import common as mav

from controller.core.vehicle_api import MODE_HOLD, MODE_OFFBOARD, VehicleControl, VehicleTelemetry
from controller.vehicle import ground_link_streams as gs
from controller.vehicle import ground_link_telemetry as tm
from controller.vehicle.ground_link_commands import CommandHandler
from controller.vehicle.ground_link_config import GroundLinkConfig
from controller.vehicle.ground_link_counters import (
    OWN_FIELDS,
    GroundLinkCounters,
    LiveCounters,
    link_counts,
)
from controller.vehicle.ground_link_ftp import FtpServer
from controller.vehicle.ground_link_mission import MissionProtocol
from controller.vehicle.ground_link_offboard import Offboard, decode_setpoint
from controller.vehicle.ground_link_params import ParamProtocol
from controller.vehicle.ground_link_schedule import Streams, stream_messages
from controller.vehicle.ground_link_status import StateAnnouncer
from hil_bridge import MavLink, open_transport

log = logging.getLogger(__name__)

SEVERITY_WARNING = mav.MAV_SEVERITY_WARNING
SEVERITY_INFO = mav.MAV_SEVERITY_INFO
STATUSTEXT_CHUNK = 50  # bytes of text per STATUSTEXT frame
STATUSTEXT_MAX_CHUNKS = 20
PEER_TIMEOUT_S = 5.0  # a ground peer unheard for this long no longer counts
_INF = math.inf


def _tlog_path(path: str | None, i: int) -> str | None:
    if path is None or i == 0:
        return path
    stem, dot, ext = str(path).rpartition(".")
    return f"{stem}-{i}.{ext}" if dot else f"{path}-{i}"


MAX_READS_PER_SERVICE = 8  # datagrams read per link and loop turn: a flood cannot stall the
# HIL link (8 a turn at 1 kHz is 8,000 a second a link; the rest waits, or the kernel drops it)
WARN_INTERVAL_S = 1.0  # a refusal of one cause is reported (STATUSTEXT, log) once per this


class GroundLink:
    """The MAVLink vehicle that ground software sees.

    urls : ground links, e.g. ``["udpout:127.0.0.1:14540", "udpout:127.0.0.1:14550"]``
        (MAVSDK's API port and the GCS port); ``udpin:HOST:PORT`` listens instead.
    vehicle : the flight core (``VehicleControl``).
    config : a ``GroundLinkConfig`` (identity, rates, timeouts, home, tlog, signing key), or
        its fields as keyword arguments.
    """

    def __init__(
        self,
        urls: Sequence[str],
        vehicle: VehicleControl,
        config: GroundLinkConfig | None = None,
        **options: Any,
    ) -> None:
        if isinstance(urls, str) or not urls:
            raise ValueError(f"GroundLink urls: {urls!r} must be a non-empty list of URLs")
        if config is not None and options:
            raise TypeError("GroundLink: give a GroundLinkConfig or its fields, not both")
        cfg = self.config = config if config is not None else GroundLinkConfig(**options)
        self._state_period_s = 1.0 / cfg.state_poll_hz

        self._links: list[MavLink] = []
        self._closed = False
        self.vehicle = vehicle
        self.system_id = cfg.system_id
        self.component_id = cfg.component_id
        self.home = cfg.home
        self.position = gs.HomeTracker(cfg.home)  # home, reset on arming (PX4)
        self.announcer = StateAnnouncer()
        self.c = LiveCounters()
        # () -> True when a HIL frame waits to be read (the vehicle sets it; None: never)
        self.hil_waiting: Callable[[], bool] | None = None
        self.streams = Streams(cfg.rates_hz, {tm.NAMED_VALUE_FLOAT: len(tm.ESTIMATE_NAMES)})
        self._estimate_index = 0  # the next NAMED_VALUE_FLOAT of the round robin
        self.offboard = Offboard(cfg.offboard_timeout_s)
        self.commands = CommandHandler(self, dedupe_s=cfg.command_dedupe_s)
        self.params = ParamProtocol(self, cfg.params_per_service)
        self.ftp = FtpServer(self)
        self.mission = MissionProtocol(
            self,
            item_timeout_s=cfg.mission_item_timeout_s,
            retries=cfg.mission_retries,
            max_items=cfg.max_mission_items,
        )
        try:
            for i, url in enumerate(urls):
                self._links.append(MavLink(
                    open_transport(url), system_id=cfg.system_id, component_id=cfg.component_id,
                    signing=cfg.signing_key, tlog_path=_tlog_path(cfg.tlog_path, i),
                ))
        except Exception:
            self.close()
            raise
        # One poll() call tells which links have data, when every transport has a file
        # descriptor; otherwise each link is read (a failed non-blocking read per link).
        filenos = [getattr(link.transport, "fileno", None) for link in self._links]
        self._poll = select.poll() if all(filenos) else None
        self._fd_link: dict[int, int] = {}
        if self._poll is not None:
            for i, fileno in enumerate(filenos):
                self._fd_link[fileno()] = i
                self._poll.register(fileno(), select.POLLIN)

        self._state_due = -_INF
        self._next_due = -_INF
        self._state_dirty = False  # an accepted command changed arm/mode: HEARTBEAT now
        self._mission_dirty = False  # the mission or its current item changed
        self._last_hb_state: tuple[bool, int] | None = None
        self._last_mission: tuple[int, int] | None = None
        self._peers: dict[tuple[int, int, int], float] = {}
        self._now_s = 0.0
        self._statustext_id = 0
        self._warned: dict[str, float] = {}  # cause -> when last reported
        self._cpu_prev: tuple[float, float] | None = None
        self._hold_retry_s = -_INF  # after a refused HOLD, when to try again
        self._dispatch = {
            "HEARTBEAT": self._on_heartbeat,
            "COMMAND_LONG": self.commands.on_command_long,
            "COMMAND_INT": self.commands.on_command_int,
            "PARAM_REQUEST_LIST": self._wrap(self.params.on_request_list),
            "PARAM_REQUEST_READ": self._wrap(self.params.on_request_read),
            "PARAM_SET": self._wrap(self.params.on_set),
            "MISSION_COUNT": self.mission.on_count,
            "MISSION_ITEM_INT": self.mission.on_item,
            "MISSION_ITEM": self.mission.on_item,
            "MISSION_REQUEST_LIST": self._wrap(self.mission.on_request_list),
            "MISSION_REQUEST_INT": lambda i, m, t: self.mission.on_request_item(i, m, True),
            "MISSION_REQUEST": lambda i, m, t: self.mission.on_request_item(i, m, False),
            "MISSION_CLEAR_ALL": self._wrap(self.mission.on_clear_all),
            "MISSION_SET_CURRENT": self._wrap(self.mission.on_set_current),
            "MISSION_ACK": self._wrap(self.mission.on_ack),
            "SET_ATTITUDE_TARGET": self._on_set_attitude_target,
            "FILE_TRANSFER_PROTOCOL": self.ftp.on_message,
            "PING": self._on_ping,
            "TIMESYNC": self._on_timesync,
        }
        # Known, harmless, nothing to do (a GCS's own status, acks of nothing we sent ...).
        self._ignored = frozenset({"SYSTEM_TIME", "STATUSTEXT", "COMMAND_ACK", "RADIO_STATUS"})

    @staticmethod
    def _wrap(fn):
        return lambda link, msg, now_s: fn(link, msg)

    # --- the loop's entry point -------------------------------------------------------
    def service(self, now_s: float) -> None:
        """Read and handle everything pending, send what is due at wall time ``now_s`` [s]."""
        self._now_s = now_s
        links = self._links
        if self._poll is None:
            for i in range(len(links)):
                self._read(i, now_s)
        else:
            for fd, _event in self._poll.poll(0):
                self._read(self._fd_link[fd], now_s)
        if now_s >= self._next_due:
            self._run_due(now_s)

    def _read(self, i: int, now_s: float) -> None:
        """Up to ``MAX_READS_PER_SERVICE`` datagrams / chunks pending on link ``i`` (one
        transport read per recv); it stops early when ``hil_waiting`` says a HIL frame is
        waiting (the HIL link comes first: a flood waits, or the kernel drops it)."""
        link = self._links[i]
        hil_waiting = self.hil_waiting
        for _ in range(MAX_READS_PER_SERVICE):
            msgs = link.recv(0.0)
            if not link.had_data:
                return
            for msg in msgs:
                self._handle(i, msg, now_s)
            if hil_waiting is not None and hil_waiting():
                self.c.hil_yields += 1
                return

    def _handle(self, link: int, msg, now_s: float) -> None:
        get_type = getattr(msg, "get_type", None)
        if get_type is None:  # a typed HIL record: not ground traffic
            self.c.unexpected += 1
            return
        kind = get_type()
        key = (link, msg.get_srcSystem(), msg.get_srcComponent())
        if key not in self._peers:
            log.info("ground link %s: peer %d/%d", self._links[link].transport.url, *key[1:])
        self._peers[key] = now_s
        handler = self._dispatch.get(kind)
        if handler is None:
            if kind in self._ignored:
                return
            self.c.unknown += 1
            return
        target = getattr(msg, "target_system", 0)
        if target not in (0, self.system_id):
            self.c.not_for_us += 1
            return
        comp = getattr(msg, "target_component", 0)
        if comp not in (0, self.component_id):
            self.c.not_for_us += 1
            return
        handler(link, msg, now_s)
        self._next_due = -_INF  # what it changed (rates, timers, state) is settled below

    # --- scheduled work ---------------------------------------------------------------
    def _run_due(self, now_s: float) -> None:
        tel: VehicleTelemetry | None = None
        if self._state_dirty or self._mission_dirty or now_s >= self._state_due:
            tel = self.vehicle.telemetry()
            if now_s >= self._state_due:
                self._state_due = now_s + self._state_period_s
                tel = self._poll_state(tel, now_s)
            self._announce(tel)
            hb_state = (tel.armed, tel.mode.custom_mode)
            if self._state_dirty or hb_state != self._last_hb_state:
                self._state_dirty = False
                self._send_heartbeat(tel)
            mission = (tel.mission_count, tel.mission_current)
            if self._mission_dirty or mission != self._last_mission:
                self._mission_dirty = False
                self._last_mission = mission
                self.broadcast(tm.mission_current(tel))
        due = self.streams.take_due(now_s)
        if due:
            if tel is None:
                tel = self.vehicle.telemetry()
            for msg_id in due:
                if msg_id == tm.NAMED_VALUE_FLOAT:  # one estimate per occurrence
                    i = self._estimate_index
                    self._estimate_index = (i + 1) % len(tm.ESTIMATE_NAMES)
                    self.broadcast(tm.named_estimate(tel, i))
                    continue
                for msg in self._build(msg_id, tel, now_s):
                    self.broadcast(msg)
        self.mission.on_timer(now_s)
        if self.params.pending:
            self.params.pump()
        self._next_due = (
            -_INF if self.params.pending
            else min(self._state_due, self.streams.next_due(), self.mission.deadline_s)
        )

    def _poll_state(self, tel: VehicleTelemetry, now_s: float) -> VehicleTelemetry:
        reached = self.vehicle.pop_reached()
        for seq in reached:
            self.broadcast(mav.MAVLink_mission_item_reached_message(seq))
        if reached:
            self._mission_dirty = True
        if (tel.mode == MODE_OFFBOARD and not self.offboard.recent(now_s)
                and now_s >= self._hold_retry_s):
            return self._offboard_lost(tel, now_s)
        return tel

    def _announce(self, tel: VehicleTelemetry) -> None:
        """INFO texts on arm / mode / adaptation changes; HOME_POSITION when home is reset."""
        for text in self.announcer.changes(tel):
            self.status_text(SEVERITY_INFO, text)
        if self.position.update(tel):
            self.broadcast(gs.home_position(tel, self.position))

    def _offboard_lost(self, tel: VehicleTelemetry, now_s: float) -> VehicleTelemetry:
        last = self.offboard.last_s
        silence = "no set point yet" if last is None else f"none for {now_s - last:.2f} s"
        result = self.vehicle.set_mode(MODE_HOLD)
        self.c.offboard_losses += 1
        if result.accepted:
            self.status_text(SEVERITY_WARNING, f"Offboard set points lost ({silence}): HOLD")
            self._state_dirty = True
            return self.vehicle.telemetry()
        self._hold_retry_s = now_s + 1.0
        self.status_text(
            mav.MAV_SEVERITY_CRITICAL,
            f"Offboard set points lost ({silence}); HOLD refused: {result.reason}",
        )
        return tel

    def _send_heartbeat(self, tel: VehicleTelemetry) -> None:
        self._last_hb_state = (tel.armed, tel.mode.custom_mode)
        self.broadcast(tm.heartbeat(tel))

    def _build(self, msg_id: int, tel: VehicleTelemetry, now_s: float) -> list:
        if msg_id == tm.HEARTBEAT:
            self._last_hb_state = (tel.armed, tel.mode.custom_mode)
            return [tm.heartbeat(tel)]
        if msg_id == tm.SYS_STATUS:
            return [self._sys_status(tel, now_s)]
        return stream_messages(msg_id, tel, self.position)

    def _sys_status(self, tel: VehicleTelemetry, now_s: float):
        cpu = time.process_time()
        load = 0
        if self._cpu_prev is not None and now_s > self._cpu_prev[1]:
            load = round(1000.0 * (cpu - self._cpu_prev[0]) / (now_s - self._cpu_prev[1]))
        self._cpu_prev = (cpu, now_s)
        good = sum(link.counters.frames_in for link in self._links)
        bad = sum(link_counts(link)["bad_frames"] for link in self._links)
        drop = round(10000.0 * bad / (good + bad)) if good + bad else 0
        return tm.sys_status(tel, load, drop, bad)

    def send_stream(self, msg_id: int, link: int) -> None:
        """Send stream ``msg_id`` once to one link (REQUEST_MESSAGE)."""
        tel = self.vehicle.telemetry()
        for msg in self._build(msg_id, tel, self._now_s):
            self.send_to(link, msg)

    # --- handlers kept here -----------------------------------------------------------
    def _on_heartbeat(self, link: int, msg, now_s: float) -> None:
        """Peers are tracked for every frame; a HEARTBEAT needs nothing more."""

    def _on_ping(self, link: int, msg, now_s: float) -> None:
        if msg.target_system == 0:  # a request; an answer to us would carry our id
            self.send_to(link, mav.MAVLink_ping_message(
                msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()))

    def _on_timesync(self, link: int, msg, now_s: float) -> None:
        if msg.tc1 == 0:  # a request
            self.send_to(link, mav.MAVLink_timesync_message(round(now_s * 1e9), msg.ts1))

    def _on_set_attitude_target(self, link: int, msg, now_s: float) -> None:
        try:
            sp = decode_setpoint(msg, self.vehicle.telemetry().t_us)
        except ValueError as exc:
            self.c.setpoints_rejected += 1
            if self.offboard.may_complain(now_s):
                self.warn(f"SET_ATTITUDE_TARGET refused: {exc}", cause="setpoint")
            return
        self.c.setpoints += 1
        self.offboard.accept(now_s)
        self.vehicle.set_offboard_setpoint(sp)

    # --- called by the protocol parts -------------------------------------------------
    def telemetry(self) -> VehicleTelemetry:
        return self.vehicle.telemetry()

    def state_changed(self) -> None:
        """An accepted command changed arm state or mode: one extra HEARTBEAT now (and the
        change is announced as by external command)."""
        self._state_dirty = True
        self.announcer.by_command()

    def mission_changed(self) -> None:
        """The mission or its current item changed: MISSION_CURRENT now."""
        self._mission_dirty = True

    def send_to(self, link: int, msg) -> None:
        self._links[link].send(msg)

    def broadcast(self, msg) -> None:
        for link in self._links:
            link.send(msg)

    def warn(self, text: str, cause: str | None = None) -> None:
        """STATUSTEXT (WARNING) of an internal message, cut to the longest text allowed.
        cause : a refusal's kind (e.g. "command 400"): reported at most once per
        ``WARN_INTERVAL_S``, the others counted in ``warnings_suppressed``."""
        if cause is not None:
            last = self._warned.get(cause)
            if last is not None and self._now_s - last < WARN_INTERVAL_S:
                self.c.warnings_suppressed += 1
                return
            if len(self._warned) > 256:
                self._warned.clear()
            self._warned[cause] = self._now_s
        limit = STATUSTEXT_CHUNK * STATUSTEXT_MAX_CHUNKS
        data = text.encode("utf-8")
        if len(data) > limit:
            text = data[: limit - 3].decode("utf-8", errors="ignore") + "..."
        log.warning("%s", text)
        self.status_text(SEVERITY_WARNING, text)

    # --- public -----------------------------------------------------------------------
    def status_text(self, severity: int, text: str) -> None:
        """STATUSTEXT to every ground peer; long texts go out in 50-byte chunks (MAVLink 2)."""
        if not isinstance(severity, int) or isinstance(severity, bool) or not 0 <= severity <= 7:
            raise ValueError(f"status_text severity {severity!r}: MAV_SEVERITY 0..7")
        if not isinstance(text, str) or not text:
            raise ValueError(f"status_text text {text!r}: a non-empty string")
        data = text.encode("utf-8")
        limit = STATUSTEXT_CHUNK * STATUSTEXT_MAX_CHUNKS
        if len(data) > limit:
            raise ValueError(f"status_text: {len(data)} bytes of text, at most {limit}")
        self.c.statustexts += 1
        if len(data) <= STATUSTEXT_CHUNK:
            self.broadcast(mav.MAVLink_statustext_message(severity, data, 0, 0))
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = []
        rest = data
        while rest:
            cut = STATUSTEXT_CHUNK
            while cut < len(rest) and (rest[cut] & 0xC0) == 0x80:  # keep UTF-8 characters whole
                cut -= 1
            chunks.append(rest[:cut])
            rest = rest[cut:]
        if len(chunks[-1]) == STATUSTEXT_CHUNK:
            chunks.append(b"")  # the last chunk must carry the terminating NUL
        ident = self._statustext_id
        for seq, chunk in enumerate(chunks):
            self.broadcast(mav.MAVLink_statustext_message(severity, chunk, ident, seq))

    @property
    def counters(self) -> GroundLinkCounters:
        values = {name: getattr(self.c, name) for name in OWN_FIELDS}
        for link in self._links:
            for name, n in link_counts(link).items():
                values[name] = values.get(name, 0) + n
        values["ground_peers"] = sum(
            1 for t in self._peers.values() if self._now_s - t <= PEER_TIMEOUT_S
        )
        return GroundLinkCounters(**values)

    def log_time_us(self, t_us: int) -> None:
        """The simulation time [µs] for the ground tlogs' stamps (the vehicle's tick)."""
        for link in self._links:
            link.log_time_us(t_us)

    @property
    def urls(self) -> list[str]:
        return [link.transport.url for link in self._links]

    def close(self) -> None:
        """Close every link (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for link in self._links:
            link.close()

    def __enter__(self) -> GroundLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

"""Both ends of the PX4 lockstep protocol (DESIGN §2, architecture §3-4).

Simulator side (``SimulatorEnd``, the plant, clock master):

* ``boot(frames_fn)`` until the first actuator frame. ``strict``: tick 0's frames are sent
  and re-sent unchanged (same ``time_usec``) every ``resend_interval_s`` (20 ms) of wall
  clock until the reply to tick 0, so no flight time passes before the controller answers.
  ``px4``: frames of ticks 0, 1, 2, ... (vehicle held still, time advancing) paced on the
  wall clock at ``rate_hz`` until the first reply of any ``time_usec`` (an autopilot needs a
  running clock to boot).
* then one tick per reply: ``send_tick(sensor, extras)``, ``wait_reply()``.
* A reply answers the current tick when its ``time_usec`` equals the tick's (``strict``) or
  is at least the tick's (``px4``: PX4 stamps its own clock, which the sensor frames set, so
  an on-time answer carries the tick's time or later). Any other reply is counted
  (``stale_replies``) and never advances the clock; a second answer to the same tick is
  counted (``duplicate_replies``).
* A missing reply: ``strict`` sends the tick's frames again (the same records;
  ``resent_ticks``) after the link's retransmission timeout, at least ``resend_s``, from the
  round trips seen so far, and again after twice as long each time (``hil_bridge.resend``:
  a slow board is not flooded with copies), so a lost datagram costs time, never the
  flight, and raises
  ``LockstepTimeout`` after ``reply_timeout_s`` naming the tick and the link counters;
  ``px4`` waits ``hold_timeout_s`` (10 ms, as Gazebo) then
  holds the last command (``missing_replies``), so a slow autopilot cannot deadlock it.
* A peer that leaves (a connection closed or reset) ends the wait at once: ``poll_reply``
  and ``wait_reply`` return None (``peer_lost``), with nothing held and nothing counted as
  missing (``px4`` still holds its last command first).

Vehicle side: ``ControllerEnd`` (``hil_bridge.lockstep_controller``).

Round-trip latency (sensor send -> receipt of its answer) goes to ``link.counters.latency``.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from hil_bridge.records import (
    FIELDS_RESET,
    MODE_FLAG_SAFETY_ARMED,
    ActuatorFrame,
    GpsFrame,
    GroundTruthFrame,
    SensorFrame,
)
from hil_bridge.resend import ResendTimer

POLICIES = ("strict", "px4")
OTHER_MAX = 10000  # other messages kept (the newest) for the process to read
MAX_DRAIN = 10000  # reads without waiting in one poll with timeout 0
_perf_ns = time.perf_counter_ns


class LockstepTimeout(RuntimeError):
    """No answer in time. ``tick`` (index), ``t_us`` and ``counters`` (snapshot) say where."""

    def __init__(self, message: str, *, tick: int, t_us: int | None, counters: Any):
        super().__init__(message)
        self.tick = tick
        self.t_us = t_us
        self.counters = counters


FramesFn = Callable[[int], tuple[SensorFrame, Sequence[Any]]]


class SimulatorEnd:
    """The plant's end of the HIL link.

    link : a ``MavLink`` (sysid 1, compid 200 by convention).
    policy : "strict" (our controller; a missing reply is an error) or "px4" (hold).
    reply_timeout_s : strict wait for a reply before ``LockstepTimeout`` [s].
    hold_timeout_s : px4 wait before holding the last command [s] (Gazebo: 10 ms).
    resend_s : strict: the shortest wait before the current tick's frames are sent again
        without its reply [s] (a lost datagram over UDP); longer when the round trips are
        (``hil_bridge.resend.ResendTimer``), at most ``resend_max_s`` between two sends.
    """

    def __init__(
        self,
        link: Any,
        policy: str = "strict",
        reply_timeout_s: float = 2.0,
        hold_timeout_s: float = 0.01,
        resend_s: float = 0.01,
        resend_max_s: float = 0.5,
    ):
        if policy not in POLICIES:
            raise ValueError(f"lockstep policy must be one of {POLICIES}, got {policy!r}")
        if not reply_timeout_s > 0:
            raise ValueError(f"reply_timeout_s must be > 0, got {reply_timeout_s}")
        if not hold_timeout_s > 0:
            raise ValueError(f"hold_timeout_s must be > 0, got {hold_timeout_s}")
        if not resend_s > 0:
            raise ValueError(f"resend_s must be > 0, got {resend_s}")
        self.resend = ResendTimer(resend_s, max(resend_s, min(resend_max_s, reply_timeout_s)))
        self._last_sent: tuple[SensorFrame, Sequence[Any]] | None = None
        self.link = link
        self.policy = policy
        self.reply_timeout_s = reply_timeout_s
        self.hold_timeout_s = hold_timeout_s
        self._lenient = policy == "px4"
        self.other_messages: deque[Any] = deque(maxlen=OTHER_MAX)
        self.tick = -1  # index of the current tick (distinct time_usec sent)
        self.t_us: int | None = None
        self.last_command: ActuatorFrame | None = None
        self.booted = False
        self.boot_frames_sent = 0
        self._answered = True
        self._sent_ns = 0
        self.rtt_ns = 0  # the round trip of the last reply that answered a tick [ns]
        self._backlog: deque[Any] = deque()
        self._c = link.counters
        # time_usec of the first armed reply that came too late to be applied (None: none)
        self.first_stale_armed_t_us: int | None = None

    # ------------------------------------------------------------------ sending

    def send_tick(self, sensor: SensorFrame, extras: Sequence[Any] = ()) -> bool:
        """Send one tick's frames (``extras`` such as GPS and truth first, None entries
        skipped, then the sensor frame, in one transport write). ``sensor.t_us`` must
        increase, except a repeat of the current tick (strict boot) or a reset frame
        (``fields_updated`` bit 31)."""
        t = sensor.t_us
        cur = self.t_us
        if t != cur:
            if cur is not None and t < cur and not sensor.fields_updated & FIELDS_RESET:
                raise ValueError(
                    f"sensor time_usec must increase: {t} after {cur} (set bit 31 to reset)"
                )
            self.tick += 1
            self.t_us = t
            self._answered = False
            self._c.ticks_sent += 1
            tlog = getattr(self.link, "tlog", None)
            if tlog is not None:
                tlog.sim_time_us = t
        self._last_sent = (sensor, extras)
        link = self.link
        enc = link.encoder
        if extras:
            frames = [enc.encode(e) for e in extras if e is not None]
            frames.append(enc.encode(sensor))
            self._sent_ns = _perf_ns()  # latency counts from the hand-over to the transport
            return link.send_frames(frames)
        frame = enc.sensor(sensor) if type(sensor) is SensorFrame else enc.encode(sensor)
        self._sent_ns = _perf_ns()
        return link.send_frame(frame)

    # ------------------------------------------------------------------ receiving

    def _take(self, timeout_s: float) -> list[Any]:
        if self._backlog:
            items = list(self._backlog)
            self._backlog.clear()
            return items
        return self.link.recv(timeout_s)

    def _answers(self, a: ActuatorFrame) -> bool:
        t = self.t_us
        return t is not None and (a.t_us >= t if self._lenient else a.t_us == t)

    def _accept(self, a: ActuatorFrame) -> ActuatorFrame:
        """Take ``a`` as the current tick's reply: its round trip, the count, the command
        held from now on."""
        rtt = self.rtt_ns = _perf_ns() - self._sent_ns
        c = self._c
        c.latency.record_ns(rtt)
        c.replies += 1
        self._answered = True
        self.last_command = a
        return a

    def _sort(self, items: list[Any], boot: bool) -> ActuatorFrame | None:
        """Route received items; return the first reply that answers (rest kept for later)."""
        c = self._c
        for k, item in enumerate(items):
            kind = type(item)
            if kind is ActuatorFrame:
                if boot or (not self._answered and self._answers(item)):
                    if k + 1 < len(items):
                        self._backlog.extend(items[k + 1 :])
                    return self._accept(item)
                if self._answered and self._answers(item):
                    c.duplicate_replies += 1
                else:
                    c.stale_replies += 1
                    if self.first_stale_armed_t_us is None and item.mode & MODE_FLAG_SAFETY_ARMED:
                        # armed on a tick the plant left unanswered (px4's policy held)
                        self.first_stale_armed_t_us = item.t_us
            elif kind is SensorFrame or kind is GpsFrame or kind is GroundTruthFrame:
                c.unexpected_msgid += 1
            else:
                self.other_messages.append(item)
        return None

    def poll_reply(self, timeout_s: float) -> ActuatorFrame | None:
        """The reply that answers the current tick, waiting at most ``timeout_s``; None if it
        has not come (or was already returned) or the peer is lost. Everything already
        received is looked at, even with ``timeout_s`` 0."""
        link = self.link
        start = _perf_ns() if timeout_s > 0 else 0
        items = self._take(timeout_s) if self._backlog else link.recv(timeout_s)
        if len(items) == 1 and not self._answered:  # the lockstep case: one reply
            a = items[0]
            if type(a) is ActuatorFrame and self._answers(a):
                return self._accept(a)
        end = start + int(timeout_s * 1e9) if timeout_s > 0 else 0
        wait = timeout_s
        spins = 0
        while True:
            if items:
                r = self._sort(items, False)
                if r is not None:
                    return r
            if items or link.had_data:  # something came: look again at once
                spins += 1
                if (end and _perf_ns() >= end) or (not end and spins > MAX_DRAIN):
                    return None
                wait = 0.0
            else:
                if not end or link.peer_lost:
                    return None
                wait = (end - _perf_ns()) / 1e9
                if wait <= 0:
                    return None
            items = self._take(wait) if self._backlog else link.recv(wait)

    def wait_reply(self) -> ActuatorFrame | None:
        """The reply to the current tick, per policy (see the module docstring); None when
        the peer is lost."""
        if self._lenient:
            waited = self.hold_timeout_s
            r = self.poll_reply(waited)
            if r is not None:
                return r
        else:
            waited = self.reply_timeout_s
            first = self.resend.rto_s
            r = self.poll_reply(first if first < waited else waited)
            if r is not None:
                self.resend.answered(self.rtt_ns * 1e-9)
                return r
            r = self._resend_until(waited, first)
            if r is not None:
                return r
        if self._lenient and self.last_command is not None:
            self._c.missing_replies += 1
            return self.last_command
        if self.link.peer_lost:
            return None
        self._c.missing_replies += 1
        raise self._timeout(
            f"lockstep ({self.policy}): no HIL_ACTUATOR_CONTROLS answering tick {self.tick} "
            f"(time_usec {self.t_us}) within {waited} s"
            + (" and no earlier command to hold" if self._lenient else "")
        )

    def _resend_until(self, timeout_s: float, waited_s: float) -> ActuatorFrame | None:
        """Strict: send the current tick's frames again, each time after twice the wait
        before (the first send was waited on ``waited_s``), until its reply comes, the peer
        is lost or ``timeout_s`` (counted from the first send) has passed."""
        give_up = self._sent_ns + int(timeout_s * 1e9)
        sent_ns = self._sent_ns
        wait = waited_s
        while not self.link.peer_lost and self._last_sent is not None:
            left = (give_up - _perf_ns()) / 1e9
            if left <= 0:
                return None
            self._c.resent_ticks += 1
            sensor, extras = self._last_sent
            self.send_tick(sensor, extras)
            self._sent_ns = sent_ns  # the round trip counts from the first send
            wait = self.resend.backoff(wait)
            r = self.poll_reply(min(left, wait))
            if r is not None:
                self.resend.answered_after_resends(wait)
                return r
        return None

    def _timeout(self, message: str) -> LockstepTimeout:
        """``LockstepTimeout`` at the current tick, the link counters appended."""
        snap = self.link.counters.snapshot()
        return LockstepTimeout(
            message + "\n" + snap.format(self.link.transport.url),
            tick=self.tick,
            t_us=self.t_us,
            counters=snap,
        )

    # ------------------------------------------------------------------ boot

    def boot(
        self,
        frames_fn: FramesFn,
        *,
        rate_hz: float = 1000.0,
        timeout_s: float = 30.0,
        resend_interval_s: float = 0.02,
    ) -> ActuatorFrame:
        """Send held-still frames on the wall clock until the first actuator frame; return it.

        frames_fn(k) -> (sensor, extras) : tick k's frames with the vehicle held still.
            strict calls it once (k = 0) and re-sends those frames every
            ``resend_interval_s``; px4 calls it for k = 0, 1, 2, ... at ``rate_hz``.
        timeout_s : give up (``LockstepTimeout``) after this much wall time.
        """
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        if not resend_interval_s > 0:
            raise ValueError(f"resend_interval_s must be > 0, got {resend_interval_s}")
        give_up = _perf_ns() + int(timeout_s * 1e9)
        period_ns = int(1e9 / rate_hz) if self._lenient else int(resend_interval_s * 1e9)
        any_reply = self._lenient  # px4: the first reply of any time ends the boot
        k = 0
        frames = frames_fn(0)
        next_send = _perf_ns()
        while True:
            sensor, extras = frames
            self.send_tick(sensor, extras)
            self.boot_frames_sent += 1
            next_send += period_ns
            now = _perf_ns()
            if next_send < now - 100 * period_ns:  # far behind the wall clock: re-anchor
                next_send = now + period_ns
            while True:
                left = next_send - _perf_ns()
                if left <= 0:
                    break
                items = self._take(left / 1e9)
                if items:
                    r = self._sort(items, any_reply)
                    if r is not None:
                        self.booted = True
                        return r
            if _perf_ns() >= give_up:
                self._c.missing_replies += 1
                raise self._timeout(
                    f"lockstep boot ({self.policy}): no HIL_ACTUATOR_CONTROLS within "
                    f"{timeout_s} s ({self.boot_frames_sent} boot frames sent, tick {self.tick}, "
                    f"time_usec {self.t_us})"
                )
            if self._lenient:
                k += 1
                frames = frames_fn(k)

    @property
    def peer_lost(self) -> bool:
        return self.link.peer_lost

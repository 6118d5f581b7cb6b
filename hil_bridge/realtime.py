"""Real-time pacing on the wall clock, and the plant's end of the link in real-time mode.

``RealtimePacer`` keeps an absolute schedule: deadline k = t0 + k / rate (integer
nanoseconds, so it never drifts), sleeps until ``spin_s`` before the deadline (optionally
receiving in that time through a ``poll(timeout_s)`` callback) and spins the rest, which
lands within a few µs of the deadline where ``time.sleep`` alone overshoots by 50-100 µs. A
deadline already passed on arrival is a late tick (counted, with its lateness); falling more
than ``max_lag_s`` behind re-anchors the schedule (``resyncs``) instead of bursting.

``RealtimeSimulatorEnd`` is the plant's side in real-time mode (DESIGN §2): each ``step``
waits for the tick's deadline while receiving replies, sends the tick's frames, and returns
the latest command (zero-order hold). Replies are matched to the ticks they answer (exact
``time_usec``; px4 policy: the newest tick at or before the stamp): on time when they arrive
before the next tick is due, ``late_replies`` after; a tick unanswered after
``window_ticks`` ticks is a ``missing_replies``. After ``silence_timeout_s`` without any
reply the link is lost: ``lost`` is True, ``step`` returns None (the plant cuts the motors
and logs the event), ``on_link_lost`` is called; the next reply restores it. Latency (send
to receipt) goes to ``link.counters.latency``.
"""

from __future__ import annotations

import dataclasses
import time
from collections import OrderedDict, deque
from collections.abc import Callable, Sequence
from typing import Any

from hil_bridge.counters import LatencyHistogram
from hil_bridge.records import (
    MODE_FLAG_SAFETY_ARMED,
    ActuatorFrame,
    GpsFrame,
    GroundTruthFrame,
    SensorFrame,
)

_perf_ns = time.perf_counter_ns


class RealtimePacer:
    """Absolute-deadline pacer.

    rate_hz : ticks per second of wall clock.
    spin_s : busy-wait this long before each deadline [s] (0 = sleep only).
    max_lag_s : when more than this behind, restart the schedule from now [s].
    clock_ns, sleep : the wall clock (integer ns) and the sleep [s] it paces with (tests
        inject a simulated pair).
    """

    def __init__(
        self,
        rate_hz: float,
        *,
        spin_s: float = 200e-6,
        max_lag_s: float = 0.1,
        clock_ns: Callable[[], int] = _perf_ns,
        sleep: Callable[[float], Any] = time.sleep,
    ):
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        if spin_s < 0:
            raise ValueError(f"spin_s must be >= 0, got {spin_s}")
        if not max_lag_s > 0:
            raise ValueError(f"max_lag_s must be > 0, got {max_lag_s}")
        self.rate_hz = rate_hz
        self._clock = clock_ns
        self._sleep = sleep
        self._period_ns = 1e9 / rate_hz
        self._spin_ns = int(spin_s * 1e9)
        self._max_lag_ns = int(max_lag_s * 1e9)
        self._t0 = 0
        self._k = 0
        self.started = False
        self.ticks = 0
        self.late_ticks = 0
        self.resyncs = 0
        self.lateness = LatencyHistogram()  # how late each late tick was
        self.wake_error = LatencyHistogram()  # wake time minus deadline of on-time ticks

    def start(self, now_ns: int | None = None) -> None:
        """Anchor the schedule: the first deadline is one period from now."""
        self._t0 = self._clock() if now_ns is None else now_ns
        self._k = 0
        self.started = True

    @property
    def next_deadline_ns(self) -> int:
        return self._t0 + int((self._k + 1) * self._period_ns)

    def wait(self, poll: Callable[[float], Any] | None = None) -> int:
        """Wait for the next deadline; return how late we are there [ns] (< 0: early never
        happens; 0..: the wake error, or the lateness of a late tick)."""
        if not self.started:
            self.start()
        clock = self._clock
        deadline = self._t0 + int((self._k + 1) * self._period_ns)
        now = clock()
        self._k += 1
        self.ticks += 1
        if now >= deadline:
            late = now - deadline
            self.late_ticks += 1
            self.lateness.record_ns(late)
            if late > self._max_lag_ns:
                self.resyncs += 1
                self._t0 = now
                self._k = 0
            return late
        spin_from = deadline - self._spin_ns
        if poll is not None:
            while now < spin_from:
                poll((spin_from - now) / 1e9)
                now = clock()
            while now < deadline:
                poll(0.0)
                now = clock()
        else:
            if now < spin_from:
                self._sleep((spin_from - now) / 1e9)
                now = clock()
            while now < deadline:
                now = clock()
        err = now - deadline
        self.wake_error.record_ns(err)
        return err


@dataclasses.dataclass(frozen=True)
class RealtimeStats:
    ticks: int
    late_ticks: int
    resyncs: int
    max_lateness_us: float
    wake_error_p99_us: float
    link_losses: int
    link_restorations: int
    lost: bool


class RealtimeSimulatorEnd:
    """The plant's end of the HIL link in real-time mode (see the module docstring).

    link : a ``MavLink``; rate_hz : sensor rate on the wall clock;
    policy : "strict" (a reply answers the tick with its exact time) or "px4" (the newest
        tick at or before the reply's stamp); silence_timeout_s : link lost after this long
    without a reply; window_ticks : ticks a reply may be late before the tick is missing.
    clock_ns, sleep : the wall clock and its sleep (``RealtimePacer``; tests inject them).
    """

    def __init__(
        self,
        link: Any,
        rate_hz: float,
        *,
        policy: str = "strict",
        silence_timeout_s: float = 0.5,
        window_ticks: int = 64,
        spin_s: float = 200e-6,
        on_link_lost: Callable[[], None] | None = None,
        on_link_restored: Callable[[], None] | None = None,
        clock_ns: Callable[[], int] = _perf_ns,
        sleep: Callable[[float], Any] = time.sleep,
    ):
        if policy not in ("strict", "px4"):
            raise ValueError(f"policy must be 'strict' or 'px4', got {policy!r}")
        if not silence_timeout_s > 0:
            raise ValueError(f"silence_timeout_s must be > 0, got {silence_timeout_s}")
        if window_ticks < 1:
            raise ValueError(f"window_ticks must be >= 1, got {window_ticks}")
        self.link = link
        self.pacer = RealtimePacer(rate_hz, spin_s=spin_s, clock_ns=clock_ns, sleep=sleep)
        self._clock = clock_ns
        self._lenient = policy == "px4"
        self._silence_ns = int(silence_timeout_s * 1e9)
        self._window = window_ticks
        self.on_link_lost = on_link_lost
        self.on_link_restored = on_link_restored
        self.latest: ActuatorFrame | None = None
        # time_usec of the earliest armed reply received, applied or not (None: none yet)
        self.first_armed_t_us: int | None = None
        self.lost = False
        self.link_losses = 0
        self.link_restorations = 0
        self.other_messages: deque[Any] = deque(maxlen=10000)
        self._pending: OrderedDict[int, int] = OrderedDict()  # t_us -> send time [ns]
        self._current_t: int | None = None
        self._last_reply_ns: int | None = None
        self._started_ns = 0
        self._c = link.counters

    def _receive(self, timeout_s: float) -> None:
        items = self.link.recv(timeout_s)
        for item in items:
            kind = type(item)
            if kind is ActuatorFrame:
                self._on_reply(item)
            elif kind is SensorFrame or kind is GpsFrame or kind is GroundTruthFrame:
                self._c.unexpected_msgid += 1
            else:
                self.other_messages.append(item)

    def _on_reply(self, a: ActuatorFrame) -> None:
        now = self._clock()
        c = self._c
        pending = self._pending
        t = a.t_us
        if t in pending:
            key = t
        elif self._lenient:
            key = None
            for k in reversed(pending):
                if k <= t:
                    key = k
                    break
        else:
            key = None
        if a.mode & MODE_FLAG_SAFETY_ARMED and (
            self.first_armed_t_us is None or t < self.first_armed_t_us
        ):  # the vehicle's flight start, even if a later reply supersedes this one unapplied
            self.first_armed_t_us = t
        if key is None:
            c.stale_replies += 1
            return
        sent = pending.pop(key)
        if self._lenient:  # older ticks can no longer be answered: missing
            while pending and next(iter(pending)) < key:
                pending.popitem(last=False)
                c.missing_replies += 1
        c.latency.record_ns(now - sent)
        if key == self._current_t:
            c.replies += 1
        else:
            c.late_replies += 1
        if self.latest is None or t >= self.latest.t_us:
            self.latest = a
        self._last_reply_ns = now
        if self.lost:
            self.lost = False
            self.link_restorations += 1
            if self.on_link_restored is not None:
                self.on_link_restored()

    def start(self) -> None:
        """Anchor the wall-clock schedule (the first ``step`` is one period later)."""
        self.pacer.start()
        self._started_ns = self._clock()

    def step(self, sensor: SensorFrame, extras: Sequence[Any] = ()) -> ActuatorFrame | None:
        """Wait for this tick's deadline (receiving meanwhile), send its frames, and return
        the command to apply: the latest reply, or None before the first or while lost."""
        if not self.pacer.started:
            self.start()
        enc = self.link.encoder  # encode first: the frames leave right at the deadline
        frames = [enc.encode(e) for e in extras if e is not None]
        frames.append(enc.encode(sensor))
        self.pacer.wait(self._receive)
        while len(self._pending) >= self._window:
            self._pending.popitem(last=False)
            self._c.missing_replies += 1
        now = self._clock()
        t = sensor.t_us
        tlog = getattr(self.link, "tlog", None)  # a MavLink (tests may wrap one)
        if tlog is not None:
            tlog.sim_time_us = t
        ok = self.link.send_frames(frames)
        if ok:
            self._pending[t] = now
        self._c.ticks_sent += 1
        self._current_t = t
        last = self._last_reply_ns
        if last is not None and not self.lost and now - last > self._silence_ns:
            self.lost = True
            self.link_losses += 1
            if self.on_link_lost is not None:
                self.on_link_lost()
        return None if self.lost else self.latest

    def finish(self, drain_s: float = 0.05) -> RealtimeStats:
        """Receive for ``drain_s`` more, count still-unanswered ticks as missing, and return
        the pacing statistics (the link's are in ``link.counters``)."""
        clock = self._clock
        end = clock() + int(drain_s * 1e9)
        while self._pending and clock() < end:
            self._receive(max(0.0, (end - clock()) / 1e9))
        self._c.missing_replies += len(self._pending)
        self._pending.clear()
        return self.stats()

    def stats(self) -> RealtimeStats:
        p = self.pacer
        return RealtimeStats(
            ticks=p.ticks,
            late_ticks=p.late_ticks,
            resyncs=p.resyncs,
            max_lateness_us=p.lateness.max_ns / 1000.0,
            wake_error_p99_us=p.wake_error.percentile_us(99.0),
            link_losses=self.link_losses,
            link_restorations=self.link_restorations,
            lost=self.lost,
        )

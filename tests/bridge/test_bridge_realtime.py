"""Real-time pacing and the real-time simulator end (wall clock is the subject here).

Tolerances are wide enough for a shared 2-core machine; the checks are about the schedule's
arithmetic (absolute deadlines, no drift) and the counting rules, not speed.
"""

from __future__ import annotations

import threading
import time

import pytest
from bridge_helpers import actuator, sensor

from hil_bridge import ControllerEnd, MavLink, memory_pair
from hil_bridge.realtime import RealtimePacer, RealtimeSimulatorEnd


def test_pacer_keeps_an_absolute_schedule_without_drift():
    # GIVEN a 500 Hz pacer and 100 ticks with uneven work (0..1.5 ms) in each
    p = RealtimePacer(500.0, spin_s=200e-6)
    p.start()
    t0 = p._t0
    for k in range(100):
        p.wait()
        time.sleep((k % 4) * 0.0005)
    p.wait()
    # THEN tick 101 wakes at t0 + 101 * 2 ms (within 2 ms), whatever the work per tick
    elapsed_ms = (time.perf_counter_ns() - t0) / 1e6
    assert elapsed_ms == pytest.approx(202.0, abs=2.0)
    assert p.ticks == 101 and p.late_ticks <= 10


def test_pacer_counts_a_late_tick_with_its_lateness():
    # GIVEN 1 kHz and one 5 ms stall
    p = RealtimePacer(1000.0)
    p.start()
    p.wait()
    time.sleep(0.005)
    late = p.wait()
    # THEN that tick is late by about 4 ms (its deadline was 1 ms after the previous one)
    assert p.late_ticks >= 1
    assert 3.0e6 <= late <= 20e6
    assert p.lateness.max_ns >= late


def test_pacer_re_anchors_when_far_behind():
    p = RealtimePacer(1000.0, max_lag_s=0.05)
    p.start()
    time.sleep(0.12)
    p.wait()
    # THEN the schedule restarts from now: the next deadline is one period ahead
    assert p.resyncs == 1
    assert 0 < p.next_deadline_ns - time.perf_counter_ns() <= 1.5e6


def _vehicle(ctl: ControllerEnd, stop: threading.Event, delay_s: float = 0.0, every: int = 1):
    n = 0
    while not stop.is_set():
        s = ctl.poll(0.05)
        if s is None:
            continue
        n += 1
        if delay_s:
            time.sleep(delay_s)
        if n % every == 0:
            ctl.answer(actuator(s.t_us))
        else:
            ctl.current = None  # this vehicle skips a frame on purpose (no answer sent)


def _rt(rate_hz=500.0, **kw):
    a, b = memory_pair()
    rt = RealtimeSimulatorEnd(MavLink(a, 1, 200), rate_hz, **kw)
    ctl = ControllerEnd(MavLink(b, 1, 1), heartbeat=None)
    return rt, ctl


def _run(rt: RealtimeSimulatorEnd, n: int, t_start: int = 0) -> list:
    cmds = []
    for k in range(n):
        cmds.append(rt.step(sensor(t_start + (k + 1) * 2000)))
    return cmds


def test_prompt_vehicle_answers_every_tick_on_time_and_the_command_is_held():
    # GIVEN a vehicle thread answering at once, 500 Hz for 200 ticks
    rt, ctl = _rt()
    stop = threading.Event()
    th = threading.Thread(target=_vehicle, args=(ctl, stop))
    th.start()
    try:
        cmds = _run(rt, 200)
    finally:
        stop.set()
        th.join(2.0)
    stats = rt.finish()
    snap = rt.link.counters.snapshot()
    # THEN almost every reply came before the next tick, latency is recorded, nothing lost
    assert snap.replies + snap.late_replies == 200 and snap.missing_replies == 0
    assert snap.replies >= 180 and snap.latency_count == 200
    # AND step returns the latest reply (zero-order hold): one tick behind the tick sent
    assert cmds[0] is None and cmds[-1].t_us in (199 * 2000, 200 * 2000)
    assert not stats.lost and stats.ticks == 200


def test_slow_vehicle_replies_are_late():
    # GIVEN a vehicle that answers 3 ms after each 2 ms tick
    rt, ctl = _rt()
    stop = threading.Event()
    th = threading.Thread(target=_vehicle, args=(ctl, stop, 0.003))
    th.start()
    try:
        _run(rt, 60)
    finally:
        stop.set()
        th.join(2.0)
    rt.finish(drain_s=0.1)
    snap = rt.link.counters.snapshot()
    # THEN its replies are counted late (it also falls behind: some ticks are missing)
    assert snap.late_replies >= 10
    assert snap.late_replies + snap.replies + snap.missing_replies == 60


def test_unanswered_ticks_are_missing_after_the_window():
    # GIVEN a vehicle answering every other frame, window 8 ticks
    rt, ctl = _rt(window_ticks=8)
    stop = threading.Event()
    th = threading.Thread(target=_vehicle, args=(ctl, stop, 0.0, 2))
    th.start()
    try:
        _run(rt, 100)
    finally:
        stop.set()
        th.join(2.0)
    rt.finish()
    snap = rt.link.counters.snapshot()
    assert snap.missing_replies == pytest.approx(50, abs=5)
    assert snap.replies + snap.late_replies == pytest.approx(50, abs=5)


def test_silence_loses_the_link_and_a_reply_restores_it():
    # GIVEN a vehicle that answers, then stops for 100 ms, then answers again
    events = []
    rt, ctl = _rt(
        silence_timeout_s=0.03,
        on_link_lost=lambda: events.append("lost"),
        on_link_restored=lambda: events.append("restored"),
    )
    stop = threading.Event()
    th = threading.Thread(target=_vehicle, args=(ctl, stop))
    th.start()
    cmds = _run(rt, 20)
    stop.set()
    th.join(2.0)
    quiet = _run(rt, 50, t_start=20 * 2000)
    # THEN after 30 ms of silence the link is lost and step returns None
    assert rt.lost and quiet[-1] is None and events == ["lost"]
    assert cmds[-1] is not None
    stop.clear()
    th = threading.Thread(target=_vehicle, args=(ctl, stop))
    th.start()
    try:
        back = _run(rt, 20, t_start=70 * 2000)
    finally:
        stop.set()
        th.join(2.0)
    assert not rt.lost and back[-1] is not None and events == ["lost", "restored"]
    assert rt.stats().link_losses == 1 and rt.stats().link_restorations == 1

"""Real-time pacing and the real-time simulator end, on a simulated wall clock (one test on the
host clock checks only that a wait never returns early): the checks are about the schedule's
arithmetic (absolute deadlines, no drift) and the counting rules, never the host's speed.
"""

from __future__ import annotations

import time

import pytest
from bridge_helpers import actuator, sensor

from hil_bridge import ControllerEnd, MavLink, memory_pair
from hil_bridge.realtime import RealtimePacer, RealtimeSimulatorEnd


class SimClock:
    """A simulated wall clock: each read costs ``read_ns``, a sleep overshoots by
    ``overshoot_ns`` (what ``time.sleep`` does on a busy host, here without the host)."""

    def __init__(self, read_ns: int = 1000, overshoot_ns: int = 80_000):
        self.t_ns = 10**12
        self.read_ns = read_ns
        self.overshoot_ns = overshoot_ns

    def __call__(self) -> int:
        self.t_ns += self.read_ns
        return self.t_ns

    def sleep(self, s: float) -> None:
        self.t_ns += int(s * 1e9) + self.overshoot_ns

    def work(self, s: float) -> None:
        self.t_ns += int(s * 1e9)


def _pacer(rate_hz: float, clock: SimClock, **kw) -> RealtimePacer:
    return RealtimePacer(rate_hz, clock_ns=clock, sleep=clock.sleep, **kw)


def test_pacer_keeps_an_absolute_schedule_without_drift():
    # GIVEN a 500 Hz pacer (200 µs spin) and 100 ticks with uneven work (0..1.5 ms) in each,
    # on a clock whose sleeps overshoot by 80 µs
    clock = SimClock()
    p = _pacer(500.0, clock, spin_s=200e-6)
    p.start()
    t0 = p._t0
    for k in range(100):
        p.wait()
        clock.work((k % 4) * 0.0005)
    p.wait()
    # THEN tick 101 wakes at t0 + 101 * 2 ms to within a clock read, whatever the work per
    # tick: the deadlines are absolute, the overshoot is spun away, nothing is late
    assert 0 <= clock.t_ns - (t0 + 101 * 2_000_000) <= clock.read_ns
    assert p.ticks == 101 and p.late_ticks == 0 and p.wake_error.max_ns <= clock.read_ns


def test_pacer_counts_a_late_tick_with_its_lateness():
    # GIVEN 1 kHz and one 5 ms stall after a tick
    clock = SimClock()
    p = _pacer(1000.0, clock)
    p.start()
    p.wait()
    clock.work(0.005)
    late = p.wait()
    # THEN that tick is late by 4 ms (its deadline was 1 ms after the previous one)
    assert p.late_ticks == 1
    assert late == pytest.approx(4.0e6, abs=2 * clock.read_ns)
    assert p.lateness.max_ns >= late


def test_pacer_re_anchors_when_far_behind():
    clock = SimClock()
    p = _pacer(1000.0, clock, max_lag_s=0.05)
    p.start()
    clock.work(0.12)
    p.wait()
    # THEN the schedule restarts from now: the next deadline is one period ahead
    assert p.resyncs == 1
    assert p.next_deadline_ns - clock.t_ns == pytest.approx(1e6, abs=2 * clock.read_ns)


def test_pacer_on_the_host_clock_wakes_after_its_deadline():
    # GIVEN the real clock: whatever the load, a wait never returns before its deadline
    p = RealtimePacer(1000.0)
    p.start()
    for _ in range(5):
        deadline = p.next_deadline_ns
        p.wait()
        assert time.perf_counter_ns() >= deadline


class _SimTimeLink:
    """A link whose waits pass on a ``SimClock``: a receive that finds nothing spends its
    whole timeout there (and none of the host's)."""

    def __init__(self, link: MavLink, clock: SimClock):
        self._link, self._clock = link, clock
        self.encoder, self.counters = link.encoder, link.counters
        self.send_frames = link.send_frames

    def recv(self, timeout_s: float) -> list:
        items = self._link.recv(0.0)
        if not items:
            self._clock.work(timeout_s)
        return items


def _sim_ends(**kw) -> tuple[SimClock, MavLink, RealtimeSimulatorEnd, ControllerEnd]:
    """A 500 Hz real-time plant end on a simulated clock (``kw``: its options), its link,
    and the vehicle end it talks to over the in-memory link."""
    clock = SimClock()
    a, b = memory_pair()
    plant_link = MavLink(a, 1, 200)
    rt = RealtimeSimulatorEnd(_SimTimeLink(plant_link, clock), 500.0, clock_ns=clock,
                              sleep=clock.sleep, **kw)
    return clock, plant_link, rt, ControllerEnd(MavLink(b, 1, 1), heartbeat=None)


def test_prompt_vehicle_answers_every_tick_on_time_and_the_command_is_held():
    # GIVEN 500 Hz for 200 ticks on a simulated clock, a vehicle answering each frame at once
    clock, plant_link, rt, ctl = _sim_ends()
    cmds = []
    for k in range(200):
        cmds.append(rt.step(sensor((k + 1) * 2000)))
        s = ctl.poll(0.0)
        clock.work(100e-6)  # the vehicle's 100 µs of work
        ctl.answer(actuator(s.t_us))
    stats = rt.finish()
    snap = plant_link.counters.snapshot()
    # THEN every reply came before the next tick, its latency recorded, nothing lost
    assert snap.replies == 200 and snap.late_replies == 0 and snap.missing_replies == 0
    assert snap.latency_count == 200 and snap.latency_p50_us >= 100.0
    # AND step returns the latest reply (zero-order hold): one tick behind the tick sent
    assert cmds[0] is None and [c.t_us for c in cmds[1:]] == [k * 2000 for k in range(1, 200)]
    assert not stats.lost and stats.ticks == 200 and stats.late_ticks == 0


def test_slow_vehicle_replies_are_late():
    # GIVEN 500 Hz on a simulated clock and a vehicle that answers 3 ms after each 2 ms tick
    clock, plant_link, rt, ctl = _sim_ends()
    for k in range(60):
        rt.step(sensor((k + 1) * 2000))
        s = ctl.poll(0.0)
        clock.work(0.003)
        ctl.answer(actuator(s.t_us))
    rt.finish(drain_s=0.1)
    snap = plant_link.counters.snapshot()
    # THEN every reply but the last tick's came after the next tick was due: late, none lost
    assert snap.late_replies == 59 and snap.replies == 1 and snap.missing_replies == 0
    assert rt.pacer.late_ticks == 59


def test_unanswered_ticks_are_missing_after_the_window():
    # GIVEN 500 Hz on a simulated clock, window 8 ticks, and a vehicle that answers every
    # other frame at once and never the others
    _clock, plant_link, rt, ctl = _sim_ends(window_ticks=8)
    for k in range(100):
        rt.step(sensor((k + 1) * 2000))
        s = ctl.poll(0.0)
        if k % 2 == 0:
            ctl.answer(actuator(s.t_us))
        else:
            ctl.current = None  # this frame is skipped on purpose (no answer sent)
    rt.finish(drain_s=0.01)
    snap = plant_link.counters.snapshot()
    # THEN the 50 unanswered ticks are missing (pushed out of the window, or still pending
    # at the end) and the 50 answers are on-time replies
    assert snap.missing_replies == 50 and snap.replies == 50 and snap.late_replies == 0


def test_silence_loses_the_link_and_a_reply_restores_it():
    # GIVEN 500 Hz on a simulated clock (30 ms silence timeout) and a vehicle that answers
    # 20 ticks at once, is silent for 50 ticks (100 ms), then answers again
    events = []
    _clock, _link, rt, ctl = _sim_ends(
        silence_timeout_s=0.03, on_link_lost=lambda: events.append("lost"),
        on_link_restored=lambda: events.append("restored"),
    )

    def fly(first: int, n: int, answering: bool) -> list:
        cmds = []
        for k in range(first, first + n):
            cmds.append(rt.step(sensor((k + 1) * 2000)))
            s = ctl.poll(0.0)
            if answering:
                ctl.answer(actuator(s.t_us))
            else:
                ctl.current = None
        return cmds

    cmds = fly(0, 20, True)
    quiet = fly(20, 50, False)
    # THEN after 30 ms of silence the link is lost and step returns None
    assert cmds[-1] is not None
    assert rt.lost and quiet[-1] is None and events == ["lost"]
    # AND the first reply after it restores the link
    back = fly(70, 20, True)
    assert not rt.lost and back[-1] is not None and events == ["lost", "restored"]
    assert rt.stats().link_losses == 1 and rt.stats().link_restorations == 1


def test_an_armed_reply_past_the_window_is_remembered_as_the_vehicles_start():
    # GIVEN a real-time plant (window 4 ticks) on a simulated clock whose vehicle reads the
    # first tick, then stalls 10 ticks before its armed answer to it arrives
    _clock, plant_link, rt, ctl = _sim_ends(window_ticks=4)
    rt.step(sensor(2000))
    first = ctl.poll(0.0)
    for k in range(2, 12):
        rt.step(sensor(k * 2000))
    ctl.answer(actuator(first.t_us))  # armed (mode 129), 10 ticks late
    rt.finish(drain_s=0.01)
    # THEN it is stale (its tick left the window): never applied, but its time is kept
    assert plant_link.counters.snapshot().stale_replies == 1 and rt.latest is None
    assert rt.first_armed_t_us == 2000


def test_an_armed_reply_superseded_before_its_tick_is_still_the_vehicles_start():
    # GIVEN a real-time plant on a simulated clock, and the vehicle's armed answers to its
    # first two ticks both arriving before the plant's third tick
    _clock, _plant_link, rt, ctl = _sim_ends()
    rt.step(sensor(2000))
    rt.step(sensor(4000))
    for _ in range(2):
        ctl.answer(actuator(ctl.poll(0.0).t_us))  # armed (mode 129)
    applied = rt.step(sensor(6000))
    # THEN the tick flies the newer one (zero-order hold), the older is the flight start
    assert applied.t_us == 4000 and rt.first_armed_t_us == 2000

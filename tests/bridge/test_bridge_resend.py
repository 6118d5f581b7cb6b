"""Strict lockstep's retransmission timer (``hil_bridge.resend``, RFC 6298) and how the
simulator end uses it: a slow peer is not flooded with copies of a tick, a lost datagram on
a fast link is still re-sent after ``resend_s``. The wall clock is injected."""

from __future__ import annotations

import pytest
from bridge_helpers import actuator, sensor

from hil_bridge import MavLink, SimulatorEnd, lockstep, memory_pair
from hil_bridge.resend import ResendTimer


def test_timeout_follows_rfc6298_from_the_first_round_trip():
    # GIVEN a timer WHEN two ticks are answered after 100 ms each without a resend
    t = ResendTimer(0.01, 0.5)
    t.answered(0.1)
    # THEN SRTT = R, RTTVAR = R/2, RTO = SRTT + 4 RTTVAR
    assert (t.srtt_s, t.rttvar_s, t.rto_s) == pytest.approx((0.1, 0.05, 0.3), abs=1e-12)
    t.answered(0.1)
    # THEN RTTVAR = 3/4 RTTVAR + 1/4 |SRTT - R|, SRTT = 7/8 SRTT + 1/8 R
    assert (t.srtt_s, t.rttvar_s, t.rto_s) == pytest.approx((0.1, 0.0375, 0.25), abs=1e-12)


def test_timeout_is_held_between_its_bounds():
    # GIVEN round trips of 50 µs (a fast link) and of 2 s (a stalled one)
    fast, slow = ResendTimer(0.01, 0.5), ResendTimer(0.01, 0.5)
    for _ in range(20):
        fast.answered(50e-6)
    slow.answered(2.0)
    # THEN the timeout is the shortest wait on one, the longest on the other
    assert fast.rto_s == 0.01 and slow.rto_s == 0.5


def test_each_resend_waits_twice_as_long_up_to_the_cap_and_the_answer_keeps_it():
    t = ResendTimer(0.01, 0.5)
    waits = [0.01]
    for _ in range(7):
        waits.append(t.backoff(waits[-1]))
    assert waits == pytest.approx([0.01, 0.02, 0.04, 0.08, 0.16, 0.32, 0.5, 0.5])
    # WHEN a tick is answered after the resend that waited 0.16 s THEN the next waits that
    t.answered_after_resends(0.16)
    assert t.rto_s == 0.16 and t.srtt_s is None  # Karn: no round-trip sample from it


def test_bounds_are_checked():
    with pytest.raises(ValueError, match="min_s <= max_s"):
        ResendTimer(0.5, 0.1)


class _SlowPeer:
    """A peer that answers each copy of a tick ``delay_s`` (fake clock) after it arrives;
    ``recv`` advances the fake clock to the next answer or by the timeout."""

    def __init__(self, sim: SimulatorEnd, delay_s: float, monkeypatch):
        self.now_ns = 0
        self.delay_ns = int(delay_s * 1e9)
        self.due: list[tuple[int, int]] = []  # (answer time ns, t_us)
        self.copies = 0
        monkeypatch.setattr(lockstep, "_perf_ns", lambda: self.now_ns)
        link = sim.link
        send_frames = link.send_frames

        def sent(frames):
            self.copies += 1
            self.due.append((self.now_ns + self.delay_ns, sim.t_us))
            return send_frames(frames)

        def recv(timeout_s):
            end = self.now_ns + int(timeout_s * 1e9)
            self.due.sort()
            if self.due and self.due[0][0] <= end:
                at, t_us = self.due.pop(0)
                self.now_ns = max(self.now_ns, at)
                return [actuator(t_us)]
            self.now_ns = end
            return []

        monkeypatch.setattr(link, "send_frames", sent)
        monkeypatch.setattr(link, "recv", recv)


def _fly(sim: SimulatorEnd, ticks: int) -> None:
    for k in range(ticks):
        t_us = 1000 * (k + 1)
        sim.send_tick(sensor(t_us), (None,))
        assert sim.wait_reply().t_us == t_us


def test_a_slow_peer_gets_a_few_copies_of_the_first_ticks_then_none(monkeypatch):
    # GIVEN strict lockstep (resend_s 10 ms) with a peer that answers after 100 ms
    a, _ = memory_pair()
    sim = SimulatorEnd(MavLink(a, 1, 200), reply_timeout_s=2.0, resend_s=0.01)
    peer = _SlowPeer(sim, 0.1, monkeypatch)
    # WHEN 50 ticks are flown
    _fly(sim, 50)
    # THEN the first ticks were re-sent at 10, 30, 70 ms and then the timeout had learnt the
    # round trip: 4 resends in all (a fixed 10 ms interval sends every tick 10 times: 450)
    resent = sim.link.counters.snapshot().resent_ticks
    assert resent <= 5, resent
    assert peer.copies == 50 + resent
    assert sim.resend.srtt_s == pytest.approx(0.1, rel=1e-6)


def test_a_lost_datagram_on_a_fast_link_is_resent_after_resend_s(monkeypatch):
    # GIVEN a peer answering after 1 ms, so the timeout sits at its 10 ms floor
    a, _ = memory_pair()
    sim = SimulatorEnd(MavLink(a, 1, 200), reply_timeout_s=2.0, resend_s=0.01)
    peer = _SlowPeer(sim, 0.001, monkeypatch)
    _fly(sim, 20)
    assert sim.resend.rto_s == 0.01
    # WHEN the next tick's first datagram is lost (its answer never comes)
    sim.send_tick(sensor(21_000), (None,))
    peer.due.clear()
    start = peer.now_ns
    # THEN it is sent again after 10 ms and answered 1 ms later
    assert sim.wait_reply().t_us == 21_000
    assert sim.link.counters.snapshot().resent_ticks == 1
    assert peer.now_ns - start == pytest.approx(11e6, abs=1)

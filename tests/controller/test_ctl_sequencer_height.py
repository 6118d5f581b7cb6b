"""The onboard sequencer (exact ticks of mission time) and the height hold."""

from __future__ import annotations

import math

import pytest

from controller.law.events import AdaptationSwitch, AttitudeStep, HeightStep, RollPulses
from controller.law.height import HeightGains, HeightHold
from controller.law.sequencer import Sequencer

A = math.radians(20.0)


def _pulse_profile(seq: Sequencer, t_end_us: int, dt_us: int = 1000) -> list[float]:
    out = []
    for t in range(0, t_end_us, dt_us):
        seq.step(t)
        out.append(seq.roll_ref_rad)
    return out


def test_roll_pulses_start_and_end_on_exact_ticks():
    # GIVEN 4 alternating pulses of 0.35 s with 1 s gaps from t = 2 s
    seq = Sequencer()
    seq.load([RollPulses(2_000_000, A, 350_000, 4, 1_000_000, True)])
    # WHEN stepped tick by tick (1 kHz)
    roll = _pulse_profile(seq, 7_000_000)
    # THEN pulse k is on during [2 + 1.35 k, 2 + 1.35 k + 0.35) s with sign (−1)^k
    for k in range(4):
        start = 2000 + 1350 * k
        sign = -1.0 if k % 2 else 1.0
        assert roll[start - 1] == 0.0
        assert roll[start] == sign * A
        assert roll[start + 349] == sign * A
        assert roll[start + 350] == 0.0
    assert sum(1 for r in roll if r != 0.0) == 4 * 350
    assert seq.done


def test_pulses_return_to_the_roll_set_point_in_force():
    # GIVEN an attitude step to 5° roll, then non-alternating pulses
    seq = Sequencer()
    five = math.radians(5.0)
    seq.load([AttitudeStep(0, five, 0.0, 0.0), RollPulses(1_000_000, A, 100_000, 2, 100_000,
                                                          False)])
    roll = _pulse_profile(seq, 1_500_000)
    # THEN the pulses sit on top of 5° and the reference returns to 5° after them
    assert roll[500] == five
    assert roll[1000] == pytest.approx(five + A)
    assert roll[1200] == pytest.approx(five + A)
    assert roll[1450] == five


def test_events_run_on_the_first_tick_at_or_after_their_time():
    # GIVEN events at times that are not on the tick grid of 4 ms
    seq = Sequencer()
    seq.load([HeightStep(10_500, 3.0), AdaptationSwitch(10_500, True)])
    # WHEN stepped at 8 ms and 12 ms
    assert seq.step(8_000) == []
    ran = seq.step(12_000)
    # THEN both run at 12 ms, in order, and are reported reached
    assert [type(e).__name__ for e in ran] == ["HeightStep", "AdaptationSwitch"]
    assert seq.height_sp_m == 3.0
    assert seq.pop_reached() == [0, 1]
    assert seq.pop_reached() == []


def test_mission_items_out_of_time_order_are_refused():
    # GIVEN items whose times decrease  WHEN loaded  THEN a clear error names both
    with pytest.raises(ValueError, match="item 1 at 1000 µs comes before item 0"):
        Sequencer().load([HeightStep(2000, 1.0), HeightStep(1000, 2.0)])


def test_set_current_skips_items():
    # GIVEN three items and the current item set to 2
    seq = Sequencer()
    seq.load([HeightStep(0, 1.0), HeightStep(0, 2.0), HeightStep(0, 3.0)])
    seq.set_current(2)
    # WHEN stepped  THEN only the last runs
    seq.step(0)
    assert seq.height_sp_m == 3.0 and seq.pop_reached() == [2]
    with pytest.raises(ValueError, match="out of range"):
        seq.set_current(4)


# -- height hold ---------------------------------------------------------------------------
def test_height_hold_feed_forward_is_weight_over_tilt_cosine():
    # GIVEN no height error, no vertical speed, κ̂ = 1
    hh = HeightHold(0.8, 9.80665, HeightGains(), 1e-3)
    # WHEN tilted by 20°  THEN F = m g / cos 20°
    f = hh.thrust(1.5, 1.5, 0.0, math.cos(math.radians(20.0)))
    assert f == pytest.approx(0.8 * 9.80665 / math.cos(math.radians(20.0)), rel=1e-12)


def test_thrust_effectiveness_estimate_finds_the_rough_design_factor():
    # GIVEN a design c_f 1.3 x the true one: the true thrust is F*/1.3 (paper_errata.md
    # note 8), the accelerometer reads T/m
    hh = HeightHold(0.8, 9.80665, HeightGains(), 1e-3)
    for _ in range(2000):
        f_star = hh.thrust(1.5, 1.5, 0.0, 1.0)
        # WHEN fed with the specific force that thrust produces for 2 s
        hh.observe((f_star / 1.3) / 0.8, f_star)
    # THEN κ̂ → 1/1.3 and the command is about 1.3 m g in design units
    assert hh.kappa == pytest.approx(1.0 / 1.3, rel=1e-6)
    assert hh.thrust(1.5, 1.5, 0.0, 1.0) == pytest.approx(1.3 * 0.8 * 9.80665, rel=1e-5)


def test_height_integral_is_frozen_while_thrust_is_clipped():
    # GIVEN a large height error and the allocation clipping the thrust from above
    hh = HeightHold(0.8, 9.80665, HeightGains(), 1e-3)
    for _ in range(100):
        hh.thrust(3.0, 1.0, 0.0, 1.0, clipped=1)
    # WHEN stepped  THEN the integral did not wind up
    assert hh.integral == 0.0
    # nor while the command itself is at its limit; with a small error it integrates
    hh.thrust(3.0, 1.0, 0.0, 1.0, clipped=0)
    assert hh.integral == 0.0
    hh.thrust(1.1, 1.0, 0.0, 1.0, clipped=0)
    assert hh.integral == pytest.approx(6.0 / 4.0 * 0.1 * 1e-3)  # ∫(v_sp − v) dt


def test_height_hold_limits_the_climb_rate():
    # GIVEN a height error of 10 m and the vehicle climbing at the limit (1.5 m/s)
    hh = HeightHold(0.8, 9.80665, HeightGains(k_i=0.0), 1e-3)
    # WHEN the thrust is computed  THEN it is the weight only (no more acceleration asked)
    assert hh.thrust(11.0, 1.0, 1.5, 1.0) == pytest.approx(0.8 * 9.80665, rel=1e-12)

"""Closed-loop acceptance: FlightCore flies the PyBullet plant over the in-memory link.

The flights are the paper's (Fig. 4-7): 20° alternating roll pulses of 0.35 s with 1 s gaps,
IMU noise of DESIGN §5. Figures per pulse: rise of the roll to 90 % of each reference step,
overshoot, the attitude's angle to q_c (RMS, max) over 0.7 s from the pulse start.

Each flight is flown with the truth estimator (HIL_STATE_QUATERNION at 1 kHz) and with the
complementary filter. With the truth estimator every figure is asserted on the true
attitude. With the filter the true attitude carries the estimate's static error, which no
controller can remove: the accelerometer's turn-on bias (σ 0.05 m/s² per axis, DESIGN §5)
is indistinguishable from a tilt of b_a/g (~0.3° per σ), and the magnetometer turns that
tilt error into a heading error of about tan(63.5°) ≈ 2 times it (0.6°..1.8° in all for the
seeds here). So with the filter the figures are asserted on the estimated attitude, the one
the controller tracks and the one the paper's figures show ("roll angle from IMU"), the
rise and overshoot also on the true roll, and the estimation error is checked to be what
the flight's accelerometer bias explains (plus 0.6° in the manoeuvres).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ctl_harness import fly

from controller.core.setup import VehicleSetup
from controller.law.events import AdaptationSwitch, AttitudeStep, HeightStep, RollPulses
from controller.law.params import DesignParams
from missions.attitude_arrays import angle_between_deg as angle_deg
from missions.metrics import PAPER, mean_over, pulse_windows
from missions.metrics import roll_step_figures as roll_steps
from missions.metrics import tilt_from_vertical_deg as tilt_deg
from missions.metrics import window_error_deg as window_error
from plant.model.events import AttachPayload
from plant.model.setup import PlantSetup

R = math.radians
WIDTH_S, GAP_S = 0.35, 1.0
ROUGH = DesignParams(inertia_kg_m2=(3.9e-3, 3.9e-3, 7.2e-3), thrust_coefficient_N_s2=7.241e-6)

# acceptance limits (issue 4)
RISE_S = PAPER.rise_time_s
OVERSHOOT_PCT = PAPER.overshoot_pct
RMS_DEG = PAPER.rms_err_deg
MAX_DEG = PAPER.max_err_deg
HOVER_OFFSET_DEG = 0.3


def _pulses(t_s: float) -> RollPulses:
    return RollPulses(round(t_s * 1e6), R(20.0), round(WIDTH_S * 1e6), 4, round(GAP_S * 1e6),
                      True)


def _fly(est: str, duration_s: float, seed: int, events=(), plant_events=(),
         design: DesignParams | None = None, **params):
    ps = PlantSetup(duration_s=duration_s, seed=seed, events=plant_events)
    vs = VehicleSetup(design=design or DesignParams(), events=tuple(events), estimator=est,
                      param_overrides=params)
    return fly(ps, vs, truth_interval_us=1000 if est == "truth" else None)


INCLINATION_RAD = R(63.157)  # the plant's magnetic field (SensorParams default)
DYNAMIC_ERROR_DEG = 0.6  # what the estimate may add in the pulses, beyond the static error


def _explained_error_deg(f) -> float:
    """The static estimation error the accelerometer bias of this flight explains: a pitch
    error b_x/g, a roll error b_y/g, the latter turned by the magnetometer into a heading
    error tan(I) times it (vehicle heading north)."""
    bx, by, _ = f.counters["accel_bias_m_s2"]
    g = DesignParams().gravity_m_s2
    return math.degrees(math.hypot(bx / g, by / g / math.cos(INCLINATION_RAD)))


def _assert_estimate_explained(f, t0: float, t1: float) -> None:
    assert _estimation_error_deg(f, t0, t1) < _explained_error_deg(f) + DYNAMIC_ERROR_DEG


def _estimation_error_deg(f, t0: float, t1: float) -> float:
    """Largest angle between estimate and truth over [t0, t1) [deg]."""
    sl = (f.t_s >= t0) & (f.t_s < t1)
    return float(np.max(angle_deg(f.quat("true_")[sl], f.quat("est_")[sl])))


def _assert_steps(f, t0: float, t1: float, n: int, source: str) -> None:
    steps = roll_steps(f, t0, t1, source=source)
    assert len(steps) == n
    for s in steps:
        assert s.rise_s <= RISE_S, (source, s)
        assert s.overshoot_pct <= OVERSHOOT_PCT, (source, s)


def _assert_nominal_pulses(f, t_start: float, first: int = 0, source: str = "true_") -> None:
    """Nominal figures of pulses ``first``..3 of a train at ``t_start``, on the true attitude
    or on the estimate (``source`` "est_"); rise and overshoot always on the truth too."""
    t0, t1 = t_start + first * (WIDTH_S + GAP_S), t_start + 4 * (WIDTH_S + GAP_S)
    _assert_steps(f, t0, t1, 2 * (4 - first), "true_")
    if source != "true_":
        _assert_steps(f, t0, t1, 2 * (4 - first), source)
    for a, b in pulse_windows(t_start, 4, WIDTH_S, GAP_S)[first:]:
        rms, mx = window_error(f, a, b, source=source)
        assert rms <= RMS_DEG, (source, a, rms)
        assert mx <= MAX_DEG, (source, a, mx)


# -- nominal: design = plant ---------------------------------------------------------------
@pytest.fixture(scope="module")
def nominal_truth():
    return _fly("truth", 7.5, 3, [_pulses(2.0)])


@pytest.fixture(scope="module")
def nominal_filter():
    return _fly("filter", 7.5, 3, [_pulses(2.0)])


@pytest.fixture(scope="module")
def nominal_filter_adaptive():
    return _fly("filter", 7.5, 3, [_pulses(2.0)], ADAPTIVE=1)


def test_nominal_pulses_meet_the_figures_with_the_truth_estimator(nominal_truth):
    # GIVEN design = plant, true states  WHEN the Fig. 5 pulses are flown
    # THEN rise <= 0.21 s, overshoot <= 6 %, error to q_c RMS <= 3°, max <= 4.5° per pulse
    _assert_nominal_pulses(nominal_truth, 2.0)


def test_nominal_hover_offset_with_the_truth_estimator(nominal_truth):
    # THEN the roll/pitch offset in hover before the pulses is <= 0.3°
    f = nominal_truth
    assert abs(mean_over(f, "true_roll_deg", 1.0, 2.0)) <= HOVER_OFFSET_DEG
    assert abs(mean_over(f, "true_pitch_deg", 1.0, 2.0)) <= HOVER_OFFSET_DEG


def test_nominal_pulses_meet_the_figures_with_the_filter(nominal_filter):
    # GIVEN the complementary filter in the loop
    # THEN the figures hold on the estimate (rise, overshoot also on the true roll), and the
    # estimate stays within the static error the accelerometer bias explains
    _assert_nominal_pulses(nominal_filter, 2.0, source="est_")
    _assert_estimate_explained(nominal_filter, 1.0, 7.5)


def test_nominal_hover_offset_with_the_filter(nominal_filter):
    # THEN the controller holds its estimate level: offset against the estimate <= 0.3°;
    # the true offset is the estimate's static error (accelerometer bias / g)
    f = nominal_filter
    for axis in ("roll", "pitch"):
        assert abs(mean_over(f, f"est_{axis}_deg", 1.0, 2.0)) <= HOVER_OFFSET_DEG
        assert abs(mean_over(f, f"true_{axis}_deg", 1.0, 2.0)) <= (
            HOVER_OFFSET_DEG + _estimation_error_deg(f, 1.0, 2.0))


def test_nominal_adaptation_leaves_the_estimates_put(nominal_filter_adaptive):
    # GIVEN design = plant, adaptation on from the start, exact hedging
    f = nominal_filter_adaptive
    d = DesignParams()
    # THEN the estimates stay at their design values and e stays near 0
    assert np.max(np.abs(f["lambda1_hat"] / d.lambda_D[0] - 1.0)) < 0.02
    assert np.max(np.abs(f["taud1_hat"])) < 0.5
    assert np.max(np.abs(f["theta1_hat"] - d.theta_D[0])) < 0.01
    assert np.max(np.abs(f["e1_rad_s"])) < 0.05


def test_nominal_adaptive_flight_equals_the_baseline_flight(nominal_filter,
                                                            nominal_filter_adaptive):
    # GIVEN the same flight with and without adaptation (same seed, same noise)
    a, b = nominal_filter, nominal_filter_adaptive
    # THEN the true roll differs by a small fraction of a degree, the figures by little
    assert np.max(np.abs(a["true_roll_deg"] - b["true_roll_deg"])) < 0.3
    for sa, sb in zip(roll_steps(a, 2.0, 7.5), roll_steps(b, 2.0, 7.5)):
        assert abs(sa.rise_s - sb.rise_s) <= 0.003
        assert abs(sa.overshoot_pct - sb.overshoot_pct) <= 0.5


# -- rough design: J_D = 0.6 J, c_f,D = 1.3 c_f (flight test 1, Fig. 4-5) --------------------
ROUGH_EVENTS = [_pulses(2.0), AdaptationSwitch(7_000_000, True), _pulses(8.0)]


@pytest.fixture(scope="module")
def rough_truth():
    return _fly("truth", 13.0, 1, ROUGH_EVENTS, design=ROUGH)


@pytest.fixture(scope="module")
def rough_filter():
    return _fly("filter", 13.0, 1, ROUGH_EVENTS, design=ROUGH)


@pytest.mark.parametrize("flight", ["rough_truth", "rough_filter"])
def test_rough_baseline_overshoots(flight, request):
    # GIVEN the rough design, adaptation off  WHEN the pulses are flown
    steps = roll_steps(request.getfixturevalue(flight), 2.0, 7.0)
    # THEN the baseline overshoots by >= 15 % (the paper's Fig. 4)
    assert np.mean([s.overshoot_pct for s in steps]) >= 15.0


def test_rough_adaptation_restores_the_nominal_figures_truth(rough_truth):
    # GIVEN adaptation switched on at 7 s  THEN from the second pulse after the switch the
    # nominal figures hold, and Λ̂/Λ_D of roll found the true 0.46
    _assert_nominal_pulses(rough_truth, 8.0, first=1)
    assert rough_truth["lambda1_hat"][-1] / ROUGH.lambda_D[0] == pytest.approx(0.46, abs=0.02)


def test_rough_adaptation_restores_the_nominal_figures_filter(rough_filter):
    _assert_nominal_pulses(rough_filter, 8.0, first=1, source="est_")
    _assert_estimate_explained(rough_filter, 1.0, 13.0)


# -- 80 g payload at the front-right arm tip (flight test 2, Fig. 6-7) ----------------------
PAYLOAD = (AttachPayload(1_000_000, 0.08, (0.1237, 0.1237, 0.0)),)
PAYLOAD_EVENTS = [AdaptationSwitch(4_000_000, True), _pulses(6.0)]


@pytest.fixture(scope="module")
def payload_truth():
    return _fly("truth", 11.0, 2, PAYLOAD_EVENTS, plant_events=PAYLOAD)


@pytest.fixture(scope="module")
def payload_filter():
    return _fly("filter", 11.0, 2, PAYLOAD_EVENTS, plant_events=PAYLOAD)


@pytest.mark.parametrize("flight", ["payload_truth", "payload_filter"])
def test_payload_without_adaptation_holds_an_offset(flight, request):
    # GIVEN the payload attached at 1 s, adaptation off  THEN roll and pitch hold >= 5°
    f = request.getfixturevalue(flight)
    assert abs(mean_over(f, "true_roll_deg", 3.0, 4.0)) >= 5.0
    assert abs(mean_over(f, "true_pitch_deg", 3.0, 4.0)) >= 5.0


def _settle_time(f, t_switch: float, t_end: float, limit_deg: float,
                 source: str = "true_") -> float:
    t = f.t_s
    tl = tilt_deg(f, source)
    sl = (t >= t_switch) & (t < t_end)
    above = np.nonzero(tl[sl] >= limit_deg)[0]
    return float(t[sl][above[-1]] - t_switch) if len(above) else 0.0


def test_payload_adaptation_removes_the_tilt_truth(payload_truth):
    # GIVEN adaptation switched on at 4 s  THEN the tilt is below 1° within 0.6 s, below
    # 0.5° in the steady hover, and the pulses meet the nominal figures
    f = payload_truth
    assert _settle_time(f, 4.0, 6.0, 1.0) <= 0.6
    sl = (f.t_s >= 5.0) & (f.t_s < 6.0)
    assert tilt_deg(f)[sl].max() < 0.5
    _assert_nominal_pulses(f, 6.0)


def test_payload_adaptation_removes_the_tilt_filter(payload_filter):
    f = payload_filter
    assert _settle_time(f, 4.0, 6.0, 1.0, "est_") <= 0.6
    sl = (f.t_s >= 5.0) & (f.t_s < 6.0)
    assert tilt_deg(f, "est_")[sl].max() < 0.5
    _assert_nominal_pulses(f, 6.0, source="est_")
    # (before the switch the vehicle flies 6° tilted, accelerating to 3 m/s: not bounded)
    _assert_estimate_explained(f, 4.0, 11.0)


# -- adaptation off equals the baseline to the last bit; switching -------------------------
@pytest.fixture(scope="module")
def off_vs_plain():
    ev = [RollPulses(1_000_000, R(20.0), 350_000, 1, 0, True)]
    ps = PlantSetup(duration_s=2.5, seed=5)
    off = fly(ps, VehicleSetup(events=tuple(ev), param_overrides={"ADAPTIVE": 0}))
    plain = fly(ps, VehicleSetup(events=tuple(ev)), augment=False)
    return off, plain


def test_adaptation_off_equals_the_plain_baseline_bit_for_bit(off_vs_plain):
    # GIVEN one flight with the MRAC built but off, one with no MRAC at all
    off, plain = off_vs_plain
    # THEN every motor command and every true state is identical to the last bit
    for name in ("cmd_u1", "cmd_u2", "cmd_u3", "cmd_u4", "true_qw", "true_qx", "true_p_rad_s"):
        assert np.array_equal(off[name], plain[name]), name


@pytest.fixture(scope="module")
def switching():
    ev = [AdaptationSwitch(1_000_000, True), RollPulses(1_200_000, R(20.0), 350_000, 2, 200_000,
                                                        True),
          AdaptationSwitch(2_600_000, False), RollPulses(2_700_000, R(20.0), 350_000, 1, 0,
                                                         True)]
    return _fly("truth", 3.3, 6, ev, design=ROUGH)


def test_switching_on_starts_without_a_jump(switching):
    # GIVEN adaptation switched on at 1.0 s (rough design, so the adaptive term grows)
    f = switching
    i = int(np.searchsorted(f.t_s, 1.0))
    # THEN on the switch tick τ_c = τ_b exactly (estimates at design, e = 0): the motor
    # commands jump only by the adaptive term, which grows from zero
    assert f["adaptive"][i] == 1 and f["adaptive"][i - 1] == 0
    for k in (1, 2, 3):
        assert f[f"tau_c{k}_N_m"][i] == f[f"tau_b{k}_N_m"][i]
    later = (f.t_s > 1.2) & (f.t_s < 2.6)
    assert np.max(np.abs(f["tau_c1_N_m"][later] - f["tau_b1_N_m"][later])) > 0.05


def test_switching_off_restores_the_baseline_exactly(switching):
    # GIVEN adaptation switched off at 2.6 s  THEN from that tick τ_c = τ_b bit for bit
    f = switching
    off = f.t_s >= 2.6
    assert np.all(f["adaptive"][off] == 0)
    for k in (1, 2, 3):
        assert np.array_equal(f[f"tau_c{k}_N_m"][off], f[f"tau_b{k}_N_m"][off])


# -- geometry: both ends must agree ------------------------------------------------------
@pytest.mark.parametrize("plant_geo, vehicle_geo, sign", [
    ("paper", "paper", 1.0), ("px4_quad_x", "px4_quad_x", 1.0), ("px4_quad_x", "paper", -1.0),
    ("paper", "px4_quad_x", -1.0),
])
def test_roll_command_rolls_the_right_way(plant_geo, vehicle_geo, sign):
    # GIVEN a roll step to +10° commanded at once
    ps = PlantSetup(duration_s=0.15, seed=1, geometry=plant_geo)
    vs = VehicleSetup(events=(AttitudeStep(0, R(10.0), 0.0, 0.0),), geometry=vehicle_geo,
                      estimator="truth")
    f = fly(ps, vs, truth_interval_us=1000)
    # WHEN flown for 0.15 s  THEN with matching profiles the vehicle rolls right (positive
    # roll rate); a mismatched pair rolls the wrong way, which makes the mismatch obvious
    assert sign * f["true_p_rad_s"][100] > 0.5


# -- pseudo-control hedging (37) -----------------------------------------------------------
def _hedge_flight(**params):
    ev = (RollPulses(100_000, R(20.0), 350_000, 2, 300_000, True),)
    return _fly("truth", 1.6, 3, ev, ADAPTIVE=1, **params)


def test_hedging_keeps_the_adaptation_from_winding_up():
    # GIVEN design = plant, adaptation on, pulses that saturate the rotors and meet the lag
    with_pch, without = _hedge_flight(MRAC_PCH=1), _hedge_flight(MRAC_PCH=0)
    # THEN with τ*_c of (37) in (35)-(36) e stays at ~0 and Λ̂ stays put; fed with the
    # allocated τ̄_c instead (no motor model) the lag winds the estimates up
    lam = DesignParams().lambda_D[0]
    assert np.max(np.abs(with_pch["e1_rad_s"])) < 0.01
    assert np.max(np.abs(with_pch["lambda1_hat"] / lam - 1.0)) < 0.01
    assert np.max(np.abs(without["e1_rad_s"])) > 0.5
    assert np.max(np.abs(without["lambda1_hat"] / lam - 1.0)) > 0.3


def test_generator_hedge_follows_what_the_rotors_deliver():
    # GIVEN a 60° roll step (the rotors saturate and lag)
    ev = (AttitudeStep(100_000, R(60.0), 0.0, 0.0),)
    plain = _fly("truth", 0.8, 3, ev)
    hedged = _fly("truth", 0.8, 3, ev, ATT_TG_HEDGE=1)

    def worst(f):
        return float(np.max(angle_deg(f.quat("true_"), f.quat("cmd_"))))

    # THEN with the generator hedged too, q_c only asks for what is achieved: the error
    # to q_c stays small (and stops being a fair metric, errata note 6); unhedged it is large
    assert worst(hedged) < 2.0
    assert worst(plain) > 8.0
    assert hedged["true_roll_deg"][-1] == pytest.approx(60.0, abs=1.0)


# -- height hold ---------------------------------------------------------------------------
def test_takeoff_from_the_ground_to_a_height_step():
    # GIVEN the vehicle on the ground, armed, a height step to 1.5 m at 0.5 s
    ps = PlantSetup(duration_s=4.5, seed=3, start="ground")
    vs = VehicleSetup(events=(HeightStep(500_000, 1.5),), estimator="truth")
    f = fly(ps, vs, truth_interval_us=1000)
    h = f["height_m"]
    # THEN it stays down before the step, climbs at the rate limit, settles without winding
    # up (the integral acts on the climb-rate error), and stays level
    assert h[: 500].max() < 0.05
    assert h.max() < 1.6
    assert abs(h[-1] - 1.5) < 0.03
    assert tilt_deg(f).max() < 1.0

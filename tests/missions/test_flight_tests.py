"""The paper's two flight tests through the runner, over UDP with both processes and MAVSDK.

The figures are checked on the vehicle's own attitude estimate, as the paper's Fig. 4-7 show
it ("from IMU"), and on the plant's true attitude. The two differ by the estimator's fixed
error: the accelerometer's turn-on bias (DESIGN §5, σ 0.05 m/s²) reads as a tilt of bias/g
and cannot be observed in hover, so the true-attitude limits carry that allowance.
"""

from __future__ import annotations

import pytest

from missions.demo import _from_second_adaptive_pulse
from missions.metrics import PAPER, summarize_steps
from missions.mission_file import load_mission
from missions.runner import RunOptions, run_mission


def _fly(tmp_path_factory, name: str) -> dict:
    out = tmp_path_factory.mktemp(name)
    result = run_mission(load_mission(name), RunOptions(out_dir=out, progress=None, gcs_url=None))
    return result.metrics


@pytest.fixture(scope="module")
def ft1(tmp_path_factory):
    return _fly(tmp_path_factory, "flight-test-1")


@pytest.fixture(scope="module")
def ft2(tmp_path_factory):
    return _fly(tmp_path_factory, "flight-test-2")


def test_flight_test_1_baseline_overshoots_with_rough_parameters(ft1):
    # GIVEN J_D = 0.6 J and design c_f = 1.3 x true WHEN the baseline flies the pulses
    base = [s for s in ft1["steps"] if not s["adaptive"]]
    mean_overshoot = sum(s["overshoot_pct"] for s in base) / len(base)
    # THEN it overshoots by 15 % or more (the paper's Fig. 4)
    assert len(base) == 8
    assert mean_overshoot >= 15.0, mean_overshoot


@pytest.mark.parametrize("source", ["imu_estimate", "truth"])
def test_flight_test_1_adaptation_restores_the_nominal_figures(ft1, source):
    m = _from_second_adaptive_pulse(ft1 if source == "truth" else ft1["imu_estimate"])
    steps = summarize_steps(m["steps"], adaptive=True)
    pulses = [p for p in m["pulses"] if p["adaptive"]]
    # THEN from the second pulse after the switch-on: rise <= 0.21 s, overshoot <= 6 %,
    # error against q_c RMS <= 3 deg and max <= 4.5 deg per pulse window (the controller
    # issue's nominal figures); the truth also carries the estimator's fixed error
    slack = 0.0 if source == "imu_estimate" else 1.0
    assert steps["steps"] == 6
    assert steps["rise_time_max_s"] <= PAPER.rise_time_s
    assert steps["overshoot_max_pct"] <= PAPER.overshoot_pct + 2.0 * slack
    assert max(p["rms_vs_cmd_deg"] for p in pulses) <= PAPER.rms_err_deg + 0.5 * slack
    assert max(p["max_vs_cmd_deg"] for p in pulses) <= PAPER.max_err_deg + slack
    base = next(s for s in ft1["tracking"]["segments"] if not s["adaptive"])
    after = next(s for s in ft1["tracking"]["segments"] if s["adaptive"])
    assert after["rms_vs_cmd_deg"] < base["rms_vs_cmd_deg"]


def test_flight_test_2_baseline_holds_a_visible_offset(ft2):
    # GIVEN 80 g at the front-right arm tip, adaptation off
    (payload,) = [e for e in ft2["payload_events"] if e["action"] == "attach_payload"]
    # THEN roll right and nose down by 5 deg or more (the paper's Fig. 6)
    assert payload["offset_roll_deg"] >= 5.0
    assert payload["offset_pitch_deg"] <= -5.0


@pytest.mark.parametrize("source", ["imu_estimate", "truth"])
def test_flight_test_2_adaptation_removes_the_offset(ft2, source):
    m = ft2 if source == "truth" else ft2["imu_estimate"]
    (switch,) = [e for e in m["adaptation_events"] if e["enabled"]]
    # THEN the tilt falls below 1 deg within 0.6 s of the switch-on and stays there, and the
    # steady tilt is below 0.5 deg (truth: plus the estimator's fixed error)
    assert switch["tilt_before_deg"] > 5.0
    assert switch["time_to_tilt_below_1deg_s"] is not None
    assert switch["time_to_tilt_below_1deg_s"] <= 0.6
    steady_limit = 0.5 if source == "imu_estimate" else 0.5 + ft2["estimation_error"]["rms_deg"]
    assert switch["steady_tilt_mean_deg"] < steady_limit


def test_flight_test_2_pulses_with_the_payload_meet_the_nominal_figures(ft2):
    m = ft2["imu_estimate"]
    steps = summarize_steps(m["steps"], adaptive=True)
    pulses = [p for p in m["pulses"] if p["adaptive"]]
    assert steps["steps"] == 8
    assert steps["rise_time_max_s"] <= PAPER.rise_time_s
    assert steps["overshoot_max_pct"] <= PAPER.overshoot_pct
    assert max(p["rms_vs_cmd_deg"] for p in pulses) <= PAPER.rms_err_deg
    assert max(p["max_vs_cmd_deg"] for p in pulses) <= PAPER.max_err_deg

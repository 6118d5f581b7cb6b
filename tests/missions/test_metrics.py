"""Metrics against analytic signals: step responses, constant offsets, exponential decays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.law.events import AdaptationSwitch, RollPulses
from missions.attitude_arrays import angle_between_deg, euler_zyx_deg, quat_mul
from missions.metrics import Telemetry, compute_metrics
from missions.mission_file import Mission
from plant.model.events import AttachPayload

DT = 1e-3


def _quat_roll(roll_deg: np.ndarray) -> np.ndarray:
    h = np.radians(roll_deg) / 2
    return np.stack((np.cos(h), np.sin(h), 0 * h, 0 * h), -1)


def _quat_rp(roll_deg: np.ndarray, pitch_deg: np.ndarray) -> np.ndarray:
    hp = np.radians(pitch_deg) / 2
    q_pitch = np.stack((np.cos(hp), 0 * hp, np.sin(hp), 0 * hp), -1)
    return quat_mul(q_pitch, _quat_roll(roll_deg))  # ZYX: yaw (0) * pitch * roll


def _telemetry(t, true_q, cmd_q, ref_q, adaptive=None) -> Telemetry:
    cols = {"t_s": t}
    for prefix, q in (("true_", true_q), ("cmd_", cmd_q), ("ref_", ref_q)):
        for i, c in enumerate("wxyz"):
            cols[f"{prefix}q{c}"] = q[:, i]
        e = euler_zyx_deg(q)
        for i, a in enumerate(("roll", "pitch", "yaw")):
            cols[f"{prefix}{a}_deg"] = e[:, i]
    cols["adaptive"] = np.zeros_like(t) if adaptive is None else adaptive
    return Telemetry(cols)


def _mission(plant_events=(), controller_events=(), adaptive=False) -> Mission:
    return Mission(
        name="synthetic",
        duration_s=10.0,
        seed=0,
        mode="lockstep",
        link="memory",
        start="hover",
        start_height_m=1.5,
        rate_hz=1000,
        geometry="paper",
        estimator="filter",
        policy="strict",
        law="paper",
        vehicle={},
        sensors={},
        design={},
        controller={"ADAPTIVE": int(adaptive)},
        plant_events=tuple(plant_events),
        controller_events=tuple(controller_events),
    )


def _second_order(t: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )
    return np.where(t >= 0, y, 0.0)


def test_step_rise_time_and_overshoot_match_the_second_order_solution():
    # GIVEN a 20 deg roll step at t = 1 s answered by an underdamped second-order system
    zeta, wn = 0.5, 20.0
    t = np.arange(0, 3.0, DT) + DT
    ref = np.where(t >= 1.0, 20.0, 0.0)
    roll = 20.0 * _second_order(t - 1.0, zeta, wn)
    tel = _telemetry(t, _quat_roll(roll), _quat_roll(ref), _quat_roll(ref))
    # WHEN its metrics are computed
    m = compute_metrics(tel, _mission())
    # THEN there is one step, with the analytic overshoot and 90 % rise time
    (step,) = m["steps"]
    expected_os = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    fine = np.linspace(0, 0.5, 500001)
    expected_rise = fine[np.argmax(_second_order(fine, zeta, wn) >= 0.9)]
    assert step["overshoot_pct"] == pytest.approx(expected_os, abs=0.05)
    assert step["rise_time_s"] == pytest.approx(expected_rise, abs=DT)
    assert step["from_deg"] == pytest.approx(0.0) and step["to_deg"] == pytest.approx(20.0)


def test_constant_error_gives_equal_rms_and_max():
    # GIVEN the vehicle 2 deg off in roll from a level command for the whole flight
    t = np.arange(0, 2.0, DT) + DT
    level = _quat_roll(np.zeros_like(t))
    tel = _telemetry(t, _quat_roll(np.full_like(t, 2.0)), level, level)
    m = compute_metrics(tel, _mission())
    # THEN RMS and max of the error against q_c and q_r are 2 deg
    for key in ("rms_vs_cmd_deg", "max_vs_cmd_deg", "rms_vs_ref_deg", "max_vs_ref_deg"):
        assert m["tracking"]["all"][key] == pytest.approx(2.0, abs=1e-9)


def test_geodesic_error_is_accurate_at_tiny_angles():
    # GIVEN two attitudes 1e-5 deg apart THEN the error angle is resolved to 1e-12 deg
    a = _quat_roll(np.array([0.0]))
    b = _quat_roll(np.array([1e-5]))
    assert angle_between_deg(a, b)[0] == pytest.approx(1e-5, rel=1e-6)


def test_payload_offset_is_the_mean_roll_and_pitch_after_settling():
    # GIVEN a payload attached at 1 s, after which the vehicle sits 3 deg roll / -2 deg pitch
    t = np.arange(0, 6.0, DT) + DT
    roll = np.where(t >= 1.0, 3.0, 0.0)
    pitch = np.where(t >= 1.0, -2.0, 0.0)
    level = _quat_roll(np.zeros_like(t))
    tel = _telemetry(t, _quat_rp(roll, pitch), level, level)
    m = compute_metrics(tel, _mission([AttachPayload(1_000_000, 0.08, (0.1, 0.1, 0.0))]))
    (ev,) = m["payload_events"]
    assert ev["offset_roll_deg"] == pytest.approx(3.0, abs=1e-6)
    assert ev["offset_pitch_deg"] == pytest.approx(-2.0, abs=1e-6)
    assert ev["tilt_deg"] == pytest.approx(
        math.degrees(math.acos(math.cos(math.radians(3)) * math.cos(math.radians(2)))), abs=1e-6
    )


def test_time_to_tilt_below_one_degree_after_the_switch_matches_the_decay():
    # GIVEN a 5 deg tilt that decays with tau = 0.2 s from the adaptation switch at 2 s
    t = np.arange(0, 6.0, DT) + DT
    tilt = np.where(t < 2.0, 5.0, 5.0 * np.exp(-(t - 2.0) / 0.2))
    level = _quat_roll(np.zeros_like(t))
    tel = _telemetry(t, _quat_roll(tilt), level, level)
    m = compute_metrics(tel, _mission(controller_events=[AdaptationSwitch(2_000_000, True)]))
    (ev,) = m["adaptation_events"]
    # THEN it stays below 1 deg from 0.2 ln 5 = 0.322 s on, and the steady tilt is ~0
    assert ev["time_to_tilt_below_1deg_s"] == pytest.approx(0.2 * math.log(5), abs=2 * DT)
    assert ev["tilt_before_deg"] == pytest.approx(5.0, abs=1e-6)
    assert ev["steady_tilt_max_deg"] < 0.01
    assert [s["adaptive"] for s in m["tracking"]["segments"]] == [False, True]


def test_pulse_windows_follow_the_pulse_train():
    # GIVEN 3 alternating pulses of 0.35 s with 1 s gaps, tracked with a 1 deg error
    ev = RollPulses(1_000_000, math.radians(20), 350_000, 3, 1_000_000, True)
    t = np.arange(0, 6.0, DT) + DT
    ref = np.zeros_like(t)
    for k in range(3):
        t0 = 1.0 + k * 1.35
        ref[(t >= t0) & (t < t0 + 0.35)] = 20.0 * (-1) ** k
    tel = _telemetry(t, _quat_roll(ref + 1.0), _quat_roll(ref), _quat_roll(ref))
    m = compute_metrics(tel, _mission(controller_events=[ev]))
    assert [p["t_s"] for p in m["pulses"]] == pytest.approx([1.0, 2.35, 3.7])
    assert [p["sign"] for p in m["pulses"]] == [1, -1, 1]
    assert all(p["window_s"] == pytest.approx(0.7) for p in m["pulses"])
    assert all(p["rms_vs_cmd_deg"] == pytest.approx(1.0, abs=1e-9) for p in m["pulses"])
    assert len(m["steps"]) == 6  # up and back for each pulse


def test_the_imu_estimate_is_measured_like_the_truth():
    # GIVEN a flight whose estimate reads level while the vehicle is 0.3 deg off in roll
    # (an accelerometer bias of 0.3 deg of tilt, unobservable in hover)
    t = np.arange(0, 2.0, DT) + DT
    level = _quat_roll(np.zeros_like(t))
    tel = _telemetry(t, _quat_roll(np.full_like(t, 0.3)), level, level)
    cols = {n: tel.column(n) for n in tel.names()}
    for i, c in enumerate("wxyz"):
        cols[f"est_q{c}"] = level[:, i]
    tel = Telemetry(cols)
    m = compute_metrics(tel, _mission())
    # THEN the truth shows the offset, the estimate does not, and their difference is reported
    assert m["hover"]["offset_roll_deg"] == pytest.approx(0.3, abs=1e-9)
    assert m["imu_estimate"]["hover"]["offset_roll_deg"] == pytest.approx(0.0, abs=1e-9)
    assert m["estimation_error"]["rms_deg"] == pytest.approx(0.3, abs=1e-9)

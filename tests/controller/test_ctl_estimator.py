"""Complementary filter (Mahony + GPS-velocity aiding), heading, height: against synthetic
kinematic truth (no plant): specific force f = Rᵀ(a − g e3), gyro = ω + b, field Rᵀ m_N."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.law import estimator as est
from controller.law import quat
from hil_bridge import records
from hil_bridge.records import GpsFrame, SensorFrame
from plant.model.baro import isa_altitude_m, isa_pressure_Pa

G = 9.80665
DT = 1e-3
DECL = math.radians(3.406)
INCL = math.radians(63.157)
M_N = (0.4824 * math.cos(INCL) * math.cos(DECL), 0.4824 * math.cos(INCL) * math.sin(DECL),
       0.4824 * math.sin(INCL))
HOME_ALT = 488.0


def _frame(k, q, w, a_N, h, bias=(0.0, 0.0, 0.0)):
    f_B = quat.rotate_inv(q, (a_N[0], a_N[1], a_N[2] - G))
    gyro = tuple(w[i] + bias[i] for i in range(3))
    fields = records.FIELDS_IMU
    if k % 10 == 0:
        fields |= records.FIELDS_MAG
    if k % 20 == 0:
        fields |= records.FIELDS_BARO
    p_hpa = isa_pressure_Pa(HOME_ALT + h) * 0.01
    return SensorFrame((k + 1) * 1000, f_B, gyro, quat.rotate_inv(q, M_N), p_hpa, 0.0,
                       HOME_ALT + h, 15.0, fields)


def _filter(**gains) -> est.ComplementaryFilter:
    base = dict(mag_decl_rad=DECL)
    base.update(gains)
    return est.ComplementaryFilter(est.EstimatorGains(**base), G, DT)


def test_the_pressure_bit_is_the_abs_pressure_bit_of_the_baro_group():
    # GIVEN the estimator's pressure bit THEN it is one bit, inside HIL_SENSOR's baro group
    assert est.FIELDS_ABS_PRESSURE & records.FIELDS_BARO == est.FIELDS_ABS_PRESSURE
    assert bin(est.FIELDS_ABS_PRESSURE).count("1") == 1


def test_isa_altitude_matches_the_plant_barometer():
    # GIVEN pressures of altitudes 0..600 m by the plant's ISA
    for alt in (0.0, 488.0, 489.5, 600.0):
        p_hpa = isa_pressure_Pa(alt) * 0.01
        # WHEN converted back by the estimator (PX4's formula)  THEN the altitude returns
        # (to 1 cm: PX4 and the plant spell the ISA exponent to different digits)
        assert est.baro_altitude_m(p_hpa) == pytest.approx(alt, abs=0.01)
        assert est.baro_altitude_m(p_hpa) == pytest.approx(isa_altitude_m(p_hpa * 100),
                                                           abs=0.01)
    # and heights above the home are exact to 0.1 mm per 10 m
    h0 = est.baro_altitude_m(isa_pressure_Pa(HOME_ALT) * 0.01)
    assert est.baro_altitude_m(isa_pressure_Pa(HOME_ALT + 10.0) * 0.01) - h0 == pytest.approx(
        10.0, abs=1e-4)


def test_initial_alignment_from_accelerometer_and_magnetometer():
    # GIVEN a vehicle at rest, tilted and turned, noise-free samples
    q_true = quat.from_euler_zyx(math.radians(12.0), math.radians(-7.0), math.radians(130.0))
    f = _filter()
    # WHEN the first frame arrives
    f.update(_frame(0, q_true, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.5))
    # THEN roll, pitch and heading are those of the truth
    assert quat.angle_between(f.q, q_true) < 1e-9
    assert f.height_m == pytest.approx(1.5, abs=0.01)


def test_gyro_bias_is_learned_at_rest():
    # GIVEN a gyro bias and the vehicle at rest (accelerometer mode, no GPS)
    bias = (0.01, -0.006, 0.008)
    q_true = quat.from_euler_zyx(0.05, -0.03, 0.7)
    f = _filter()
    # WHEN 30 s of samples are filtered
    for k in range(30000):
        f.update(_frame(k, q_true, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, bias))
    # THEN the bias estimate converges and the attitude is right
    assert np.allclose(f.bias, bias, atol=2e-4)
    assert quat.angle_between(f.q, q_true) < math.radians(0.02)
    assert f.mode == "accel"


def _accelerated_tilted_flight(vel_w: float, seconds: float, start_error_deg: float = 0.0):
    """Drag-free flight at a constant 10° roll: the thrust accelerates the vehicle east at
    g tan 10°, the accelerometer reads only the thrust along −b_z (it never sees the tilt)."""
    roll = math.radians(10.0)
    q_true = quat.from_euler_zyx(roll, 0.0, 0.0)
    a_N = (0.0, G * math.tan(roll), 0.0)
    f = _filter(vel_w_rad_s=vel_w, tilt_gate_rad=0.0)
    f.update(_frame(0, q_true, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0))
    f.q = quat.mul(q_true, quat.from_axis_angle((1.0, 0.0, 0.0), math.radians(start_error_deg)))
    v = [0.0, 0.0, 0.0]
    for k in range(1, int(seconds / DT)):
        v = [v[i] + DT * a_N[i] for i in range(3)]
        if k % 100 == 0:
            f.gps(GpsFrame((k + 1) * 1000, 47.0, 8.0, 489.0, tuple(v), math.hypot(v[0], v[1]),
                           None, 0.5, 0.8))
        f.update(_frame(k, q_true, (0.0, 0.0, 0.0), a_N, 1.0))
    return f, q_true


def test_gps_velocity_aiding_keeps_the_tilt_in_accelerated_flight():
    # GIVEN a drag-free 10° tilted accelerating flight, the filter 2° off at the start
    f, q_true = _accelerated_tilted_flight(vel_w=1.2, seconds=12.0, start_error_deg=2.0)
    # WHEN GPS velocity aids it  THEN the estimate converges to the true tilt
    assert quat.angle_between(f.q, q_true) < math.radians(0.1)
    assert f.mode == "gps"


def test_accelerometer_alone_is_fooled_in_accelerated_flight():
    # GIVEN the same flight without GPS aiding (classic Mahony on the accelerometer)
    f, q_true = _accelerated_tilted_flight(vel_w=0.0, seconds=5.0)
    # WHEN filtered  THEN the estimate drifts toward "level": the reason for GPS aiding
    assert quat.angle_between(f.q, q_true) > math.radians(5.0)


def test_heading_follows_the_magnetometer_with_declination():
    # GIVEN a vehicle at rest heading 250°, the estimate started 20° off in heading
    q_true = quat.from_euler_zyx(0.0, 0.0, math.radians(250.0))
    f = _filter()
    f.update(_frame(0, q_true, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0))
    f.q = quat.mul(quat.from_axis_angle((0, 0, 1), math.radians(20.0)), q_true)
    # WHEN 20 s are filtered  THEN the heading is the truth's (declination removed)
    for k in range(1, 20000):
        f.update(_frame(k, q_true, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0))
    assert quat.angle_between(f.q, q_true) < math.radians(0.05)


def test_heading_correction_never_tilts_the_estimate():
    # GIVEN a large heading error only  WHEN one magnetometer correction acts
    q_true = quat.from_euler_zyx(math.radians(5.0), math.radians(-4.0), 0.3)
    f = _filter(k_p=0.0, k_i=0.0, k_mag=5.0)
    f.update(_frame(0, q_true, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0))
    f.q = quat.mul(quat.from_axis_angle((0, 0, 1), 0.5), q_true)
    tilt0 = quat.tilt_cos(f.q)
    for k in range(1, 2000):
        f.update(_frame(k, q_true, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0))
    # THEN the tilt of the estimate is unchanged (yaw-only correction about NED z)
    assert quat.tilt_cos(f.q) == pytest.approx(tilt0, abs=1e-9)


def test_height_and_vertical_speed_track_a_climb():
    # GIVEN level flight climbing at 0.5 m/s from 1 m, noise-free baro at 50 Hz
    q = quat.IDENTITY
    f = _filter()
    h, vz = 1.0, 0.5
    for k in range(15000):
        f.update(_frame(k, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), h))
        h += vz * DT
    # WHEN 15 s are filtered  THEN height and climb rate converge to the truth
    assert f.height_m == pytest.approx(h - vz * DT, abs=0.01)
    assert f.vz_up_m_s == pytest.approx(vz, abs=0.01)


def test_reset_bit_restarts_the_filter():
    # GIVEN a running filter  WHEN a frame with the reset bit arrives
    q1 = quat.from_euler_zyx(0.2, 0.0, 0.0)
    f = _filter()
    for k in range(100):
        f.update(_frame(k, quat.IDENTITY, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0))
    s = _frame(0, q1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 3.0)
    f.update(s._replace(fields_updated=s.fields_updated | records.FIELDS_RESET))
    # THEN it aligns afresh on that frame
    assert quat.angle_between(f.q, q1) < 1e-9
    assert f.height_m == pytest.approx(3.0, abs=0.01)


def test_a_skipped_sample_is_integrated_over_its_real_interval():
    # GIVEN a constant body rate, and every other sample missing (a real-time link)
    w = (0.4, -0.2, 0.3)
    f = _filter(k_p=0.0, k_i=0.0, k_mag=0.0, vel_w_rad_s=0.0)
    f.update(_frame(0, quat.IDENTITY, w, (0.0, 0.0, 0.0), 1.0))
    q_true = quat.IDENTITY
    for k in range(2, 2001, 2):
        q_true = quat.integrate(q_true, w, 2 * DT)
        # WHEN only the even samples arrive
        f.update(_frame(k, q_true, w, (0.0, 0.0, 0.0), 1.0))
    # THEN the attitude integrates over 2 ms per sample and follows the truth
    assert quat.angle_between(f.q, q_true) < 1e-9

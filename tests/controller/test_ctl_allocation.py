"""Control allocation (13) with prioritized saturation (22), ESC map, PCH motor model (37)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.law.allocation import SAT_ROLL_PITCH, SAT_THRUST, SAT_YAW, Allocator, EscMap
from controller.law.hedging import MotorModel
from controller.law.params import DesignParams, rotor_geometry

D = DesignParams()
L = D.arm_length_m / math.sqrt(2.0)
CM = D.moment_coefficient_m


def _alloc(profile: str = "paper") -> Allocator:
    return Allocator.from_design(D, rotor_geometry(profile, D.arm_length_m))


def test_paper_mixer_is_eq13():
    # GIVEN the paper profile  WHEN its mixer is built  THEN it is M of (13) exactly
    a = _alloc("paper")
    expect = np.array([[-L, -L, L, L], [-L, L, -L, L], [CM, -CM, -CM, CM], [1, 1, 1, 1]])
    assert np.allclose(a.M, expect, atol=1e-15)


def test_px4_quad_x_roll_and_yaw_signs():
    # GIVEN PX4's quad-X order (1 FR, 2 RL, 3 FL, 4 RR; 1 and 2 spin CCW)
    a = _alloc("px4_quad_x")
    # WHEN a positive roll torque (right wing down) is allocated at hover thrust
    f = a.unsaturated(0.1, 0.0, 0.0, D.weight_N)
    # THEN the left rotors (2 RL, 3 FL) push harder than the right ones (1 FR, 4 RR)
    assert f[1] > f[0] and f[2] > f[3]
    # and a positive yaw torque speeds up the CCW rotors 1 and 2
    fy = a.unsaturated(0.0, 0.0, 0.01, D.weight_N)
    assert fy[0] > fy[2] and fy[1] > fy[3]


def test_allocation_inverts_the_mixer_inside_the_limits():
    # GIVEN wrenches well inside the rotor limits
    a = _alloc()
    rng = np.random.default_rng(5)
    for tx, ty, tz, f in rng.uniform((-0.2, -0.2, -0.02, 6.0), (0.2, 0.2, 0.02, 9.0), (50, 4)):
        # WHEN allocated
        res = a.allocate(tx, ty, tz, f)
        # THEN nothing saturates and M f reproduces the wrench (13)
        assert res.saturation == 0
        assert np.allclose(a.wrench(res.thrust_N), (tx, ty, tz, f), atol=1e-12)
        assert res.tau_N_m == (tx, ty, tz) and res.thrust_total_N == f


def test_saturated_roll_pitch_keeps_its_direction():
    # GIVEN a roll/pitch torque far beyond the authority (~0.97 N m)
    a = _alloc()
    tx, ty = 3.0, -1.2
    # WHEN allocated at hover thrust
    res = a.allocate(tx, ty, 0.0, D.weight_N)
    # THEN it is scaled down along its own direction, and some rotor sits on a limit
    assert res.saturation & SAT_ROLL_PITCH
    sx, sy, _ = res.tau_N_m
    assert sx / sy == pytest.approx(tx / ty, rel=1e-12)
    assert 0.0 < sx < tx
    f = res.thrust_N
    assert min(f) == pytest.approx(D.thrust_min_N) or max(f) == pytest.approx(D.thrust_max_N)
    assert np.allclose(a.wrench(f)[:3], res.tau_N_m, atol=1e-12)


def _roll_pitch_feasible(a: Allocator, tx: float, ty: float) -> bool:
    """Some collective keeps every rotor inside its limits with this roll/pitch torque."""
    rp = a.unsaturated(tx, ty, 0.0, 0.0)
    mf = a.unsaturated(0.0, 0.0, 0.0, 1.0)
    lo = max((a.fmin[i] - rp[i]) / mf[i] for i in range(4))
    hi = min((a.fmax[i] - rp[i]) / mf[i] for i in range(4))
    return lo <= hi


def test_roll_pitch_is_scaled_exactly_to_the_edge_of_feasibility():
    # GIVEN roll/pitch torques in every direction around the authority edge (~0.97 N m),
    # with per-rotor limits that differ
    a = Allocator(rotor_geometry("paper", D.arm_length_m), CM, (0.05, 0.1, 0.0, 0.2),
                  (3.9, 3.5, 4.0, 2.0))
    rng = np.random.default_rng(8)
    saturated = kept = 0
    for ang, mag in zip(rng.uniform(0, 2 * math.pi, 400), rng.uniform(0.2, 1.4, 400)):
        tx, ty = mag * math.cos(ang), mag * math.sin(ang)
        # WHEN allocated
        res = a.allocate(tx, ty, 0.0, 6.0)
        sx, sy, _ = res.tau_N_m
        if res.saturation & SAT_ROLL_PITCH:
            # THEN a scaled torque is the largest feasible one along its direction
            saturated += 1
            k = sx / tx
            assert _roll_pitch_feasible(a, k * tx * (1 - 1e-9), k * ty * (1 - 1e-9))
            assert not _roll_pitch_feasible(a, k * tx * (1 + 1e-6), k * ty * (1 + 1e-6))
        else:
            # AND an unscaled one is feasible and passed on unchanged
            kept += 1
            assert (sx, sy) == (tx, ty) and _roll_pitch_feasible(a, tx, ty)
    assert saturated > 50 and kept > 50


def test_yaw_is_given_up_first():
    # GIVEN a roll torque the rotors can just deliver, and a large yaw torque on top
    a = _alloc()
    res_roll = a.allocate(0.6, 0.0, 0.0, D.weight_N)
    assert res_roll.saturation == 0
    # WHEN yaw is added
    res = a.allocate(0.6, 0.0, 0.15, D.weight_N)
    # THEN roll and thrust are untouched while yaw is reduced
    assert res.saturation == SAT_YAW
    assert res.tau_N_m[0] == 0.6 and res.thrust_total_N == D.weight_N
    assert 0.0 <= res.tau_N_m[2] < 0.15
    assert np.allclose(a.wrench(res.thrust_N), (*res.tau_N_m, res.thrust_total_N), atol=1e-12)


def test_thrust_is_given_up_before_roll_pitch():
    # GIVEN full thrust demand with a roll torque
    a = _alloc()
    res = a.allocate(0.5, 0.0, 0.0, 4.0 * D.thrust_max_N)
    # WHEN allocated  THEN thrust is clipped and the roll torque is kept in full
    assert res.saturation & SAT_THRUST and not res.saturation & SAT_ROLL_PITCH
    assert res.tau_N_m[0] == 0.5
    assert res.thrust_total_N < 4.0 * D.thrust_max_N


def test_never_below_minimum_nor_above_maximum_speed():
    # GIVEN arbitrary (also absurd) wrenches, per-motor limits that differ
    fmin = (0.06, 0.08, 0.07, 0.09)
    fmax = (3.9, 3.7, 3.8, 3.6)
    a = Allocator(rotor_geometry("paper", D.arm_length_m), CM, fmin, fmax)
    rng = np.random.default_rng(9)
    for tx, ty, tz, f in rng.uniform((-5, -5, -1, -5), (5, 5, 1, 30), (2000, 4)):
        # WHEN allocated
        res = a.allocate(tx, ty, tz, f)
        # THEN every rotor stays inside its own limits (no motor halts in flight)
        for i in range(4):
            assert fmin[i] - 1e-12 <= res.thrust_N[i] <= fmax[i] + 1e-12


def test_esc_map_inverts_the_plant_esc():
    # GIVEN a thrust per rotor
    esc = EscMap(D)
    f = (1.0, 2.0, D.thrust_min_N, D.thrust_max_N)
    # WHEN mapped to a target speed and an ESC command (ω_tar = c_u1 u + c_u0, §II-B)
    w = esc.rotor_speed(f)
    u = esc.command(w)
    # THEN c_f ω² gives the thrust back, and the command reproduces ω_tar
    assert np.allclose([D.thrust_coefficient_N_s2 * x * x for x in w], f, rtol=1e-14)
    assert np.allclose([D.esc_gain_rad_s * x + D.esc_offset_rad_s for x in u], w, rtol=1e-14)
    assert u[2] == pytest.approx(0.0, abs=1e-14) and u[3] == pytest.approx(1.0, abs=1e-14)


def test_motor_model_follows_the_first_order_lag():
    # GIVEN the design motor model at rest at 300 rad/s, a step of the target to 600 rad/s
    a = _alloc()
    mm = MotorModel(D, a, 1e-3, timing="end")
    mm.reset_to_speed((300.0,) * 4)
    # WHEN stepped for one time constant (50 ticks of 1 ms, T_M = 50 ms)
    for _ in range(50):
        thrust = mm.step((600.0,) * 4)
    # THEN the speed covered 1 − e⁻¹ of the step (11) and the thrust is c_f ω² times 4 (12)
    w = 600.0 - 300.0 * math.exp(-1.0)
    assert mm.omega_rad_s[0] == pytest.approx(w, rel=1e-12)
    assert thrust[3] == pytest.approx(4 * D.thrust_coefficient_N_s2 * w * w, rel=1e-12)


def test_motor_model_start_timing_uses_the_speed_before_the_tick():
    # GIVEN the plant's convention (thrust of a tick from the speed it starts with)
    a = _alloc()
    mm = MotorModel(D, a, 1e-3, timing="start")
    mm.reset_to_speed((400.0,) * 4)
    # WHEN a new target is applied
    out = mm.step((800.0,) * 4)
    # THEN this tick's thrust is still that of 400 rad/s
    assert out[3] == pytest.approx(4 * D.thrust_coefficient_N_s2 * 400.0 ** 2, rel=1e-14)

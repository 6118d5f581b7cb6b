"""Rotors (paper §II-B): ESC map, limits, first-order lag (11), thrust (12), M (13)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.model.params import VehicleParams, geometry_profile
from plant.model.rotors import Rotors

DT = 1e-3


def _rotors(**vehicle) -> Rotors:
    v = VehicleParams(**vehicle)
    return Rotors(v, geometry_profile("paper", v.rotor_offset_m), DT)


def test_esc_map_and_limits():
    # GIVEN armed commands WHEN set THEN ω_tar = c_u1 u + c_u0, clipped to [0, 1] in u and to
    # the speed limits
    r = _rotors(rotor_speed_max_rad_s=800.0)
    r.command((0.0, 0.5, 1.0, 1.7), armed=True)
    assert r.targets_rad_s == [100.0, 100.0 + 369.0, 800.0, 800.0]
    assert r.commands == [0.0, 0.5, 1.0, 1.0]
    r.command((-0.3, 0.0, 0.0, 0.0), armed=True)
    assert r.targets_rad_s[0] == 100.0


def test_disarmed_means_spin_down_with_the_lag():
    # GIVEN rotors at 600 rad/s WHEN disarmed for 3 T_M THEN they decay as e^{-t/T} toward 0
    r = _rotors()
    r.set_speeds((600.0,) * 4)
    r.command((0.9,) * 4, armed=False)
    assert r.targets_rad_s == [0.0] * 4
    for _ in range(150):
        r.step()
    assert r.speeds_rad_s[0] == pytest.approx(600.0 * math.exp(-3.0), rel=1e-9)


def test_non_finite_command_is_counted_and_the_previous_one_kept():
    # GIVEN a valid command then a NaN on motor 2 WHEN set THEN motor 2 keeps 0.4, counted
    r = _rotors()
    r.command((0.4, 0.4, 0.4, 0.4), armed=True)
    r.command((0.5, math.nan, 0.5, math.inf), armed=True)
    assert r.commands == [0.5, 0.4, 0.5, 0.4]
    assert r.invalid_commands == 2


def _fit_time_constant(t: np.ndarray, w: np.ndarray, w_final: float) -> float:
    """Least-squares T of w(t) = w_f + (w_0 − w_f) e^{−t/T} (log-linear)."""
    y = np.log(np.abs(w - w_final))
    slope = np.polyfit(t, y, 1)[0]
    return -1.0 / slope


def _response(r: Rotors, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Times and speeds of rotor 1 over ``n`` steps."""
    w = []
    for _ in range(n):
        r.step()
        w.append(r.speeds_rad_s[0])
    return DT * np.arange(1, n + 1), np.array(w)


@pytest.mark.parametrize(("t_up", "t_down"), [(None, None), (0.0125, 0.025)])
def test_step_response_is_first_order_with_the_configured_constants(t_up, t_down):
    # GIVEN rotors at idle WHEN u steps 0 -> 0.8 and back THEN the speed follows a first
    # order with T_up (spin-up) and T_down (spin-down), each within 2 %
    r = _rotors(motor_time_constant_up_s=t_up, motor_time_constant_down_s=t_down)
    v = r.vehicle
    r.set_speeds((100.0,) * 4)
    r.command((0.8,) * 4, armed=True)
    w_f = 738.0 * 0.8 + 100.0
    t, up = _response(r, int(3 * v.time_constant_up_s / DT))
    assert _fit_time_constant(t, up, w_f) == pytest.approx(
        v.time_constant_up_s, rel=0.02
    )
    start = r.speeds_rad_s[0]
    r.command((0.0,) * 4, armed=True)
    t, down = _response(r, int(3 * v.time_constant_down_s / DT))
    assert down[0] < start
    assert _fit_time_constant(t, down, 100.0) == pytest.approx(
        v.time_constant_down_s, rel=0.02
    )


def test_wrench_is_m_13_times_the_thrusts():
    # GIVEN unequal rotor speeds WHEN the wrench about the origin is formed THEN
    # (τx, τy, τz, F) = M f with f_i = c_f ω_i² (12, 13)
    r = _rotors()
    speeds = (400.0, 500.0, 600.0, 700.0)
    r.set_speeds(speeds)
    f = np.array([5.57e-6 * w * w for w in speeds])
    m = np.array(r.geometry.allocation_matrix(0.0244))
    thrust, tx, ty, tz = r.wrench_B()
    assert np.allclose((tx, ty, tz, thrust), m @ f, rtol=1e-12)


def test_efficiency_scales_one_motor():
    # GIVEN motor 3 at 50 % efficiency WHEN thrusts are formed THEN only f_3 halves
    r = _rotors()
    r.set_speeds((500.0,) * 4)
    r.set_efficiency(3, 0.5)
    f = r.thrusts_N()
    assert f[2] == pytest.approx(0.5 * f[0], rel=1e-12) and f[0] == f[1] == f[3]
    with pytest.raises(ValueError, match="motor = 5"):
        r.set_efficiency(5, 0.5)


def test_torque_about_a_shifted_centre_of_mass():
    # GIVEN equal thrusts F and a CoM at (cx, cy) WHEN the torque about it is formed THEN
    # τ = −c × (0, 0, −F) = (cy F, −cx F, 0)
    r = _rotors()
    r.set_speeds((600.0,) * 4)
    thrust, tx, ty, tz = r.wrench_B(0.01, 0.02)
    assert (tx, ty) == pytest.approx((0.02 * thrust, -0.01 * thrust), rel=1e-12)
    assert tz == pytest.approx(0.0, abs=1e-15)

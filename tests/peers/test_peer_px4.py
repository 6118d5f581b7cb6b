"""PX4's cascade (controller.peers.px4): the tilt-prioritized attitude P against hand-computed
cases and PX4's own AttitudeControlTest, the rate PID's pieces (integrator, i_factor,
anti-windup, D on the measurement, filters), the torque scaling, the 64-pair convergence grid
on the rigid body and the 20° step through allocation and motor lag."""

from __future__ import annotations

import cmath
import itertools
import math

import numpy as np
import pytest
from peer_loops import DESIGN, GEOMETRY, fly_rigid, fly_step, grid_attitudes

from controller.law import quat
from controller.law.allocation import Allocator
from controller.law.params import DesignParams, rotor_geometry
from controller.peers.px4 import (
    I_FACTOR_RATE_RAD_S,
    Px4AttitudeP,
    Px4Cascade,
    Px4RatePid,
    butterworth2_coefficients,
    px4_normalized_torque_unit,
)
from controller.peers.px4_gains import PX4_PARAM_SPECS, Px4Gains, px4_gains

R = math.radians
BIG = (1000.0, 1000.0, 1000.0)
DT = 1e-3


# -- attitude P ----------------------------------------------------------------------------
def test_yaw_weight_scaling_gives_the_yaw_gain_on_a_pure_yaw_error():
    # GIVEN PX4's default P (6.5, 6.5, 2.8), yaw weight 0.4, a pure yaw set point of 0.1 rad
    att = Px4AttitudeP((6.5, 6.5, 2.8), 0.4, BIG)
    q_d = (math.cos(0.05), 0.0, 0.0, math.sin(0.05))
    # WHEN evaluated at the identity
    sp = att.update(quat.IDENTITY, q_d)
    # THEN no roll/pitch, and yaw = 2 (K_z / w) sin(w ψ/2) ≈ ψ K_z (PX4: within 1e-4)
    assert sp[0] == 0.0 and sp[1] == 0.0
    assert sp[2] == pytest.approx(2.0 * (2.8 / 0.4) * math.sin(0.4 * 0.05), abs=1e-15)
    assert sp[2] == pytest.approx(0.1 * 2.8, abs=1e-4)


def test_zero_yaw_weight_gives_no_actuation_and_no_nan():
    # GIVEN the corner case of yaw weight 0 and a pure yaw error
    att = Px4AttitudeP((6.5, 6.5, 2.8), 0.0, BIG)
    # WHEN evaluated  THEN no actuation at all (and finite)
    assert att.update(quat.IDENTITY, (math.cos(0.05), 0.0, 0.0, math.sin(0.05))) == (0.0,) * 3


def test_tilt_error_is_corrected_by_the_shortest_tilt_without_yaw():
    # GIVEN a set point of 20° roll at 90° heading (ZYX) seen from the level identity, w = 0
    att = Px4AttitudeP((6.5, 6.5, 2.8), 0.0, BIG)
    q_d = quat.from_euler_zyx(R(20.0), 0.0, R(90.0))
    # WHEN evaluated
    sp = att.update(quat.IDENTITY, q_d)
    # THEN the desired thrust axis (sin 20°, 0, cos 20°) is reached by pitching alone:
    # ω = (0, K_y 2 sin(10°), 0), no roll, no yaw
    assert sp == pytest.approx((0.0, 6.5 * 2.0 * math.sin(R(10.0)), 0.0), abs=1e-14)


def test_full_yaw_weight_gives_the_plain_quaternion_p():
    # GIVEN w = 1 (no tilt priority) and an arbitrary attitude and set point
    att = Px4AttitudeP((6.5, 6.1, 2.8), 1.0, BIG)
    q = quat.from_euler_zyx(R(10), R(-25), R(40))
    q_d = quat.from_euler_zyx(R(-30), R(15), R(-100))
    # WHEN evaluated
    sp = att.update(q, q_d)
    # THEN ω = K ⊙ 2 Im(canonical(q⁻¹ ⊗ q_d))
    e = quat.positive(quat.mul(quat.conj(q), q_d))
    assert sp == pytest.approx((6.5 * 2 * e[1], 6.1 * 2 * e[2], 2.8 * 2 * e[3]), abs=1e-13)


def test_rate_set_point_is_clipped_to_the_rate_limits():
    # GIVEN a 90° roll error and −90° pitch error (P·e far above PX4's 220 °/s)
    lim = (R(220.0), R(220.0), R(200.0))
    att = Px4AttitudeP((6.5, 6.5, 2.8), 0.4, lim)
    # WHEN evaluated  THEN each axis sits exactly on its limit, with the error's sign
    assert att.update(quat.IDENTITY, quat.from_axis_angle((1, 0, 0), R(90)))[0] == lim[0]
    assert att.update(quat.IDENTITY, quat.from_axis_angle((0, 1, 0), R(-90)))[1] == -lim[1]
    assert att.update(quat.IDENTITY, quat.from_axis_angle((0, 0, 1), R(150)))[2] == lim[2]


_PX4_QARRAY = [(1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1),
               (0.698, 0.024, -0.681, -0.220), (-0.820, -0.313, 0.225, -0.423),
               (0.599, -0.172, 0.755, -0.204), (0.216, -0.662, 0.290, -0.656)]


def test_px4_kinematic_convergence_grid():
    # GIVEN PX4's AttitudeControlConvergenceTest: gains (.5, .6, .3), w .4, its 8 x 8
    # attitudes, the state rotated by the rate set point each step and negated (antipodal)
    att = Px4AttitudeP((0.5, 0.6, 0.3), 0.4, (100.0, 100.0, 100.0))
    qs = [quat.normalize(tuple(float(x) for x in v)) for v in _PX4_QARRAY]
    for start, goal in itertools.product(qs, qs):
        q = start
        last = math.inf
        for _ in range(100):
            sp = att.update(q, goal)
            n = math.sqrt(sum(x * x for x in sp))
            # THEN the output shrinks every step (until round-off) ...
            assert n < last or n < 1e-12, (start, goal)
            last = n
            q = quat.mul(q, quat.from_rotation_vector(sp))
            q = tuple(-x for x in q)
        # ... and the state ends on the goal within 1e-9 rad, in under 100 steps
        assert quat.angle_between(goal, q) < 1e-9, (start, goal)


# -- rate PID ------------------------------------------------------------------------------
def _pid(**kw) -> Px4RatePid:
    base = dict(dgyro_cutoff_hz=0.0, yaw_tq_cutoff_hz=0.0)
    base.update(kw)
    return Px4RatePid(Px4Gains(**base), DT)


def test_rate_pid_first_output_is_p_and_feed_forward():
    # GIVEN a fresh PID with a feed-forward gain, the body at rest, a rate set point
    pid = _pid(rate_ff=(0.05, 0.02, 0.1))
    sp = (1.0, -2.0, 0.5)
    # WHEN updated once  THEN τ = P e + FF ω_sp (integral and D still zero)
    out = pid.update((0.0, 0.0, 0.0), sp)
    assert out == pytest.approx((0.15 + 0.05, -2 * 0.15 - 2 * 0.02, 0.5 * 0.2 + 0.5 * 0.1),
                                abs=1e-15)


def test_integral_accumulates_i_e_dt_with_the_i_factor():
    # GIVEN a constant rate error of 0.5 rad/s on every axis
    pid = _pid()
    e = 0.5
    for _ in range(200):
        pid.update((0.0, 0.0, 0.0), (e, e, e))
    # THEN after 200 ticks the integral is 200 I f e Δt, f = 1 − (e / 400°/s)²
    f = 1.0 - (e / I_FACTOR_RATE_RAD_S) ** 2
    assert pid.integral == pytest.approx([200 * 0.2 * f * e * DT, 200 * 0.2 * f * e * DT,
                                          200 * 0.1 * f * e * DT], rel=1e-12)


def test_i_factor_reduces_then_stops_integration_at_large_rate_errors():
    # GIVEN rate errors of 200 °/s and 400 °/s (PX4: < 25 % reduction, then none)
    pid = _pid()
    pid.update((0.0, 0.0, 0.0), (R(200.0), R(400.0), R(500.0)))
    # THEN the roll integral grows with factor 0.75, pitch and yaw not at all
    assert pid.integral[0] == pytest.approx(0.75 * 0.2 * R(200.0) * DT, rel=1e-12)
    assert pid.integral[1] == pytest.approx(0.0, abs=1e-18)
    assert pid.integral[2] == 0.0


def test_integral_is_clipped_to_its_limit():
    # GIVEN a long constant error  WHEN integrated for 10 s  THEN |I| = INT_LIM exactly
    pid = _pid(int_lim=(0.3, 0.2, 0.1))
    for _ in range(10000):
        pid.update((0.0, 0.0, 0.0), (2.0, -2.0, 2.0))
    assert pid.integral == [0.3, -0.2, 0.1]


def test_saturated_axis_integrates_only_out_of_saturation():
    # GIVEN an integral built up, then roll flagged saturated positive, pitch negative
    pid = _pid()
    for _ in range(100):
        pid.update((0.0, 0.0, 0.0), (1.0, -1.0, 0.0))
    i0 = list(pid.integral)
    pid.set_saturation((True, False, False), (False, True, False))
    # WHEN the error keeps pushing into the saturation  THEN those integrals freeze
    for _ in range(50):
        pid.update((0.0, 0.0, 0.0), (1.0, -1.0, 0.0))
    assert pid.integral[0] == i0[0] and pid.integral[1] == i0[1]
    # WHEN the error reverses  THEN they unwind at I e Δt per tick
    pid.update((0.0, 0.0, 0.0), (-1.0, 1.0, 0.0))
    f = 1.0 - (1.0 / I_FACTOR_RATE_RAD_S) ** 2
    assert pid.integral[0] == pytest.approx(i0[0] - 0.2 * f * DT, rel=1e-12)
    assert pid.integral[1] == pytest.approx(i0[1] + 0.2 * f * DT, rel=1e-12)


def test_landed_freezes_the_integrator():
    # GIVEN a cascade on the ground (PX4's land detector: landed) with a rate error
    law = Px4Cascade(DESIGN, GEOMETRY, DT)
    law.set_landed(True)
    for _ in range(100):
        law.torque(quat.IDENTITY, (0.0,) * 3, quat.from_euler_zyx(0.1, 0, 0), (0.0,) * 3,
                   (0.0,) * 3)
    # THEN nothing is integrated; after take-off it integrates again
    assert law.rate.integral == [0.0, 0.0, 0.0]
    law.set_landed(False)
    law.torque(quat.IDENTITY, (0.0,) * 3, quat.from_euler_zyx(0.1, 0, 0), (0.0,) * 3,
               (0.0,) * 3)
    assert law.rate.integral[0] > 0.0


def test_set_point_step_gives_no_derivative_kick():
    # GIVEN the D term on (PX4 default) and the body at rest
    pid = Px4RatePid(Px4Gains(yaw_tq_cutoff_hz=0.0), DT)
    pid.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    # WHEN the rate set point steps  THEN the output is P Δω_sp: D acts on the measurement
    out = pid.update((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    i = pid.integral  # updated after the output: not yet in it
    assert out == pytest.approx((0.15, 0.15, 0.2), abs=1e-15) and i[0] > 0.0


def test_derivative_of_a_rate_ramp_gives_minus_d_times_the_acceleration():
    # GIVEN the measured rate ramping at a = 3 rad/s² on roll, the set point following it
    pid = Px4RatePid(Px4Gains(yaw_tq_cutoff_hz=0.0), DT)
    a = 3.0
    for k in range(600):
        w = a * k * DT
        out = pid.update((w, 0.0, 0.0), (w, 0.0, 0.0))
    # THEN after the 20 Hz Butterworth settles (unit DC gain) τ_x = −D a, ω̇_f = a
    assert pid.accel_f[0] == pytest.approx(a, rel=1e-9)
    assert out[0] == pytest.approx(-0.003 * a, rel=1e-9)


def test_butterworth_has_unit_dc_gain_and_minus_3db_at_the_cutoff():
    # GIVEN PX4's 2nd-order filter at 20 Hz, sampled at 1 kHz
    b0, b1, b2, a1, a2 = butterworth2_coefficients(1000.0, 20.0)

    def gain(f_hz: float) -> float:
        z = cmath.exp(-2j * math.pi * f_hz / 1000.0)
        return abs((b0 + b1 * z + b2 * z * z) / (1.0 + a1 * z + a2 * z * z))

    # THEN |H| = 1 at DC and 1/√2 at the (pre-warped) cutoff
    assert gain(0.0) == pytest.approx(1.0, abs=1e-12)
    assert gain(20.0) == pytest.approx(1.0 / math.sqrt(2.0), abs=1e-12)


def test_butterworth_refuses_a_cutoff_above_nyquist():
    # GIVEN a 300 Hz D-term cutoff at a 500 Hz tick  THEN a clear error, not a silent bypass
    with pytest.raises(ValueError, match="250"):
        Px4RatePid(Px4Gains(dgyro_cutoff_hz=300.0), 2e-3)


def test_yaw_output_low_pass_is_first_order_at_the_cutoff():
    # GIVEN the 2 Hz yaw torque low-pass and a constant yaw rate error
    pid = Px4RatePid(Px4Gains(dgyro_cutoff_hz=0.0, rate_i=(0.0, 0.0, 0.0)), DT)
    alpha = DT / (DT + 1.0 / (2.0 * math.pi * 2.0))
    n = 80
    for _ in range(n):
        out = pid.update((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    # THEN after n ticks τ_z = P e (1 − (1 − α)^n); roll and pitch untouched
    assert out[2] == pytest.approx(0.2 * (1.0 - (1.0 - alpha) ** n), rel=1e-12)
    assert out[0] == 0.0


def test_reset_forgets_integral_filters_and_flags():
    pid = Px4RatePid(Px4Gains(), DT)
    for k in range(100):
        pid.update((0.01 * k, 0.0, 0.0), (1.0, 1.0, 1.0))
    pid.set_saturation((True, True, True), (False, False, False))
    # WHEN reset  THEN the next output is that of a fresh PID
    pid.reset()
    fresh = Px4RatePid(Px4Gains(), DT)
    assert pid.update((0.3, 0.1, 0.0), (1.0, 1.0, 1.0)) == fresh.update((0.3, 0.1, 0.0),
                                                                         (1.0, 1.0, 1.0))
    assert pid.integral == fresh.integral


# -- torque scaling, feedback, feed-forward ----------------------------------------------------
def test_authority_unit_is_2_tmax_l_and_2_cm_tmax():
    # GIVEN the reference vehicle  THEN (0.968, 0.968, 0.191) N m (notes §1.2)
    law = Px4Cascade(DESIGN, GEOMETRY, DT, Px4Gains(torque_norm="authority"))
    t, l = DESIGN.thrust_max_N, DESIGN.arm_length_m / math.sqrt(2.0)
    assert law.torque_unit == pytest.approx((2 * t * l, 2 * t * l,
                                             2 * DESIGN.moment_coefficient_m * t), rel=1e-12)
    assert law.torque_unit == pytest.approx((0.968, 0.968, 0.191), abs=1e-3)


@pytest.mark.parametrize("profile", ["paper", "px4_quad_x"])
def test_px4_unit_is_that_of_the_px4_mixer_normalization(profile):
    # GIVEN an X frame (either motor order), rotor thrust fractions of T_max
    d = DesignParams(arm_length_m=0.25, moment_coefficient_m=0.016)
    unit = px4_normalized_torque_unit(d, rotor_geometry(profile, d.arm_length_m))
    t, l = d.thrust_max_N, d.arm_length_m / math.sqrt(2.0)
    # THEN a unit roll moves each rotor by T_max/√2 (2√2 T l), a unit yaw by T_max (4 c_m T)
    assert unit == pytest.approx((2 * math.sqrt(2) * t * l, 2 * math.sqrt(2) * t * l,
                                  4 * d.moment_coefficient_m * t), rel=1e-12)


def test_cascade_torque_is_the_normalized_torque_times_the_unit():
    law = Px4Cascade(DESIGN, GEOMETRY, DT)
    q = quat.from_euler_zyx(R(5), R(-3), R(2))
    tau = law.torque(q, (0.2, -0.1, 0.05), quat.IDENTITY, (0.0,) * 3, (0.0,) * 3)
    u = law.torque_unit
    assert tau == pytest.approx(tuple(law.tau_norm[k] * u[k] for k in range(3)), rel=1e-15)
    assert u == pytest.approx((1.369, 1.369, 0.382), abs=1e-3)


def test_feed_forward_is_the_command_rate_in_body_components():
    # GIVEN a command 30° away with a command rate (C components)
    law = Px4Cascade(DESIGN, GEOMETRY, DT)
    q = quat.from_euler_zyx(R(10), R(20), R(-30))
    q_c = quat.from_euler_zyx(R(-5), R(25), R(-10))
    w_c = (0.4, -0.3, 0.6)
    law.torque(q, (0.0,) * 3, q_c, w_c, (5.0, 5.0, 5.0))
    with_ff = law.rate_sp
    law.torque(q, (0.0,) * 3, q_c, (0.0,) * 3, (0.0,) * 3)
    # THEN the rate set point moves by R_BC ᶜω_c (and ω̇_c is not used)
    expected = quat.rotate_inv(quat.mul(quat.conj(q_c), q), w_c)
    assert np.subtract(with_ff, law.rate_sp) == pytest.approx(expected, abs=1e-14)


def test_on_the_command_the_rate_set_point_is_the_command_rate():
    # GIVEN the body on a tilted command yawing about the world z at 0.5 rad/s (PX4's
    # TiltedYawDoesNotDoubleCount): ᶜω_c = R_CN (0, 0, r) = (−sin(tilt) r, 0, cos(tilt) r)
    law = Px4Cascade(DESIGN, GEOMETRY, DT)
    tilt, r = 0.5, 0.5
    q_c = quat.from_axis_angle((0, 1, 0), tilt)
    w_c = quat.rotate_inv(q_c, (0.0, 0.0, r))
    law.torque(q_c, w_c, q_c, w_c, (0.0,) * 3)
    assert law.rate_sp == pytest.approx((-math.sin(tilt) * r, 0.0, math.cos(tilt) * r),
                                        abs=1e-15)


def test_rotor_commands_do_not_depend_on_the_design_thrust_coefficient():
    # GIVEN the same flight state, designs with c_f,D = c_f and c_f,D = 1.3 c_f (the rough
    # design of flight test 1), the collective the same in true thrust
    q = quat.from_euler_zyx(R(8), R(-5), R(20))
    w, q_c, w_c = (0.3, -0.2, 0.1), quat.from_euler_zyx(R(15), 0.0, R(25)), (0.5, 0.1, 0.2)
    speeds = []
    for k in (1.0, 1.3):
        d = DesignParams(thrust_coefficient_N_s2=k * DESIGN.thrust_coefficient_N_s2)
        law = Px4Cascade(d, GEOMETRY, DT)
        tau = law.torque(q, w, q_c, w_c, (0.0,) * 3)
        f = Allocator.from_design(d, GEOMETRY).allocate(*tau, k * DESIGN.weight_N).thrust_N
        speeds.append([math.sqrt(fi / d.thrust_coefficient_N_s2) for fi in f])
    # THEN the rotor speed commands are identical: the torque unit scales with T_max,D
    assert speeds[0] == pytest.approx(speeds[1], rel=1e-12)


def test_saturation_feedback_flags_the_cut_axes():
    # GIVEN a roll torque far beyond the authority, a negative pitch torque that fits
    law = Px4Cascade(DESIGN, GEOMETRY, DT)
    alloc = Allocator.from_design(DESIGN, GEOMETRY)
    tau = (5.0, -0.1, 0.0)
    res = alloc.allocate(*tau, DESIGN.weight_N)
    # WHEN fed back  THEN roll and pitch (scaled together, direction kept) are saturated in
    # their signs, yaw not
    law.saturation_feedback(tau, res.tau_N_m)
    assert law.rate.sat_pos == [True, False, False]
    assert law.rate.sat_neg == [False, True, False]
    law.saturation_feedback(tau, tau)
    assert law.rate.sat_pos == [False] * 3 and law.rate.sat_neg == [False] * 3


# -- gains and parameters --------------------------------------------------------------------
def test_parameter_defaults_are_the_dataclass_defaults():
    # GIVEN the PX4_* ParamSpecs  THEN read as a table they give Px4Gains() (PX4's defaults)
    defaults = {s.name: s.default for s in PX4_PARAM_SPECS}
    g = px4_gains(defaults.__getitem__)
    ref = Px4Gains()
    for name in ("att_p", "rate_max_rad_s", "rate_p", "rate_i", "rate_d", "rate_ff", "int_lim"):
        assert getattr(g, name) == pytest.approx(getattr(ref, name), rel=1e-6), name
    assert (g.yaw_weight, g.dgyro_cutoff_hz, g.yaw_tq_cutoff_hz, g.torque_norm) == (
        ref.yaw_weight, ref.dgyro_cutoff_hz, ref.yaw_tq_cutoff_hz, ref.torque_norm)


@pytest.mark.parametrize("kw, match", [
    (dict(rate_p=(0.15, -0.1, 0.2)), "rate_p"),
    (dict(att_p=(6.5, 6.5)), "att_p"),
    (dict(yaw_weight=1.5), "yaw_weight"),
    (dict(int_lim=(0.3, math.nan, 0.3)), "int_lim"),
    (dict(torque_norm="normalized"), "torque_norm"),
])
def test_bad_gains_are_refused_by_name(kw, match):
    with pytest.raises(ValueError, match=match):
        Px4Gains(**kw)


def test_retuning_keeps_the_integrator():
    # GIVEN a flying cascade with an integral built up
    law = Px4Cascade(DESIGN, GEOMETRY, DT)
    for _ in range(200):
        law.torque(quat.IDENTITY, (0.0,) * 3, quat.from_euler_zyx(0.1, 0, 0), (0.0,) * 3,
                   (0.0,) * 3)
    i0 = list(law.rate.integral)
    # WHEN new gains arrive (a parameter set)  THEN the integral is kept, the gains change
    law.set_gains(Px4Gains(att_p=(4.0, 4.0, 2.0)))
    assert law.rate.integral == i0 and law.attitude.kx == 4.0


# -- closed loops ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def grid():
    # PX4's rate loop runs at 400 Hz by default (IMU_GYRO_RATEMAX)
    atts = grid_attitudes()
    return [fly_rigid(Px4Cascade(DESIGN, GEOMETRY, 2.5e-3), s, g, 2.5e-3, 12.0)
            for s, g in itertools.product(atts, atts)]


def test_grid_has_64_pairs_with_179_degree_errors(grid):
    assert len(grid) == 64
    assert max(r.d0 for r in grid) > R(178.9)


def test_grid_rotates_the_short_way(grid):
    # GIVEN every pair, the sign of q flipped every tick, exact torque on the rigid body
    # THEN the error never grows beyond where it started (no unwinding, even from 179°)
    for r in grid:
        assert r.d.max() <= r.d0 + 1e-9


def test_grid_corrects_the_tilt_first(grid):
    # THEN the thrust axis is within 1e-3 rad of the goal's after 5 s in every case, while
    # the (weighted, integrator-tailed) heading takes longer
    for r in grid:
        assert r.tilt[round(5.0 / 2.5e-3) - 1:].max() < 1e-3
    assert max(r.d[round(5.0 / 2.5e-3) - 1] for r in grid) > 2e-3


def test_grid_every_case_converges(grid):
    # THEN every case ends within 5e-4 rad (0.03°) of its goal after 12 s
    for r in grid:
        assert r.d[-1] < 5e-4


@pytest.fixture(scope="module")
def step():
    return fly_step(Px4Cascade(DESIGN, GEOMETRY, DT))


def test_step_response_overshoot_at_most_10_percent(step):
    # GIVEN the 20° roll step of q_r through the generator, allocation and the 50 ms lag
    # THEN the roll overshoots by at most 10 % (measured 2.6 %)
    assert step.overshoot_pct(20.0) <= 10.0


def test_step_response_rises_and_settles(step):
    # THEN 90 % within 0.25 s (measured 0.22 s) and on 20° within 0.1° at 1.5 s
    assert step.rise_s(20.0) <= 0.25
    assert abs(step.roll_deg[-1] - 20.0) < 0.1


def test_authority_scaling_makes_the_same_gains_softer():
    # GIVEN PX4's gains on the smaller "authority" unit (1/√2 of PX4's mixer unit on roll)
    soft = fly_step(Px4Cascade(DESIGN, GEOMETRY, DT, Px4Gains(torque_norm="authority")))
    px4 = fly_step(Px4Cascade(DESIGN, GEOMETRY, DT))
    # THEN the inner loop is slower against the motor lag: the overshoot grows by > 5 points
    assert soft.overshoot_pct(20.0) > px4.overshoot_pct(20.0) + 5.0


def test_an_impossible_filter_cutoff_does_not_stop_the_flight_core():
    # GIVEN the PX4 law at 250 Hz WHEN the D-term cutoff is set above half the tick rate
    from controller.core.flight_core import FlightCore
    from controller.core.setup import VehicleSetup

    core = FlightCore(VehicleSetup(law="px4", rate_hz=250))
    before = core.law
    core.params.set("PX4_DGYRO_CUT", 150.0)
    core.params_changed()
    # THEN the law keeps its gains, and the refusal is counted and explained
    assert core.law is before
    assert core.counters.refused_gains == 1 and "150" in core.gain_error

"""Baseline law (24, derived), nominal closed loop (25), Lyapunov function (26) and the
trajectory generator (20)-(21), against analytic solutions and PX4's convergence grid."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from controller.bench import law_numpy
from controller.law import quat
from controller.law.baseline import PaperBaseline
from controller.law.quat import HystereticSwitch
from controller.law.trajectory import TrajectoryGenerator

J = (6.5e-3, 6.5e-3, 1.2e-2)
KQ, KW = 300.0, 17.0


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _wdot(w, tau):
    """Euler's equation (10) for J = J_D: J ω̇ = −ω × Jω + τ."""
    h = (J[0] * w[0], J[1] * w[1], J[2] * w[2])
    g = _cross(w, h)
    return tuple((tau[i] - g[i]) / J[i] for i in range(3))


def _rk4(q, w, tau_fn, dt):
    """One RK4 step of q̇ = ½ q ⊗ (0, ω), J ω̇ = −ω×Jω + τ(q, ω)."""
    def f(q, w):
        dq = quat.mul(q, (0.0, *w))
        return tuple(0.5 * x for x in dq), _wdot(w, tau_fn(q, w))

    def add(a, b, s):
        return tuple(x + s * y for x, y in zip(a, b))

    k1q, k1w = f(q, w)
    k2q, k2w = f(add(q, k1q, dt / 2), add(w, k1w, dt / 2))
    k3q, k3w = f(add(q, k2q, dt / 2), add(w, k2w, dt / 2))
    k4q, k4w = f(add(q, k3q, dt), add(w, k3w, dt))
    q = tuple(q[i] + dt / 6 * (k1q[i] + 2 * k2q[i] + 2 * k3q[i] + k4q[i]) for i in range(4))
    w = tuple(w[i] + dt / 6 * (k1w[i] + 2 * k2w[i] + 2 * k3w[i] + k4w[i]) for i in range(3))
    return quat.normalize(q), w


# -- the residual test of paper_errata.md note 3 ------------------------------------------
def _residual_rms(printed: bool) -> float:
    """Fly the nominal rigid body (J = J_D, no lag) at 1 kHz with the baseline and a
    3-axis command while the body has a cross-axis rate; RMS of ω̇_BC − RHS of (25)."""
    dt = 1e-3
    law = PaperBaseline(J, KQ, KW)
    gen = TrajectoryGenerator(22.0, 1.6, dt)
    gen.reset(quat.IDENTITY)
    q_r = quat.from_euler_zyx(0.5, -0.3, 1.0)
    q, w = quat.IDENTITY, (0.0, 1.5, -1.0)  # a rate across the command's axis
    rows = []
    for _ in range(800):
        q_c, w_c, wd_c = gen.step(q_r)
        tau = law.torque(q, w, q_c, w_c, wd_c)
        if printed:
            # the printed (24): +ω × ᴮω_C instead of −ω × ᴮω_C
            bw_c = tuple(a - b for a, b in zip(w, law.omega_bc))
            c = _cross(w, bw_c)
            tau = tuple(t + 2.0 * J[i] * c[i] for i, t in enumerate(tau))
        rows.append((law.omega_bc, law.log_e))
        q, w = _rk4(q, w, lambda q_, w_, tau=tau: tau, dt)  # torque held over the tick
    wbc = np.array([r[0] for r in rows])
    lg = np.array([r[1] for r in rows])
    dwbc = (wbc[2:] - wbc[:-2]) / (2 * dt)
    rhs = -KQ * lg[1:-1] - KW * wbc[1:-1]
    return float(np.sqrt(np.mean(np.sum((dwbc - rhs) ** 2, axis=1))))


def test_derived_baseline_follows_the_nominal_closed_loop():
    # GIVEN the derived baseline (errata note 3) on the nominal plant, cross-axis rates
    # WHEN flown  THEN ω̇_BC follows (25) to within 0.1 rad/s² RMS (the ZOH of 1 kHz)
    assert _residual_rms(printed=False) < 0.1


def test_printed_baseline_misses_the_nominal_closed_loop():
    # GIVEN the printed transport-term sign of (24)
    # WHEN flown the same way  THEN it misses (25) by far more (this is why it is derived)
    assert _residual_rms(printed=True) > 0.5


def test_baseline_agrees_with_its_numpy_oracle_on_random_inputs():
    # GIVEN 300 random estimates and commands (unit quaternions of both hemispheres, body
    # rates up to 6 rad/s, command accelerations up to 60 rad/s²) and a random inertia/gains
    rng = np.random.default_rng(2024)
    worst = 0.0
    for _ in range(300):
        j = rng.uniform(2e-3, 2e-2, 3)
        kq, kw = rng.uniform(50.0, 500.0), rng.uniform(5.0, 40.0)
        q, qc = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 4)))
        w, wc = rng.uniform(-6.0, 6.0, (2, 3))
        wcd = rng.uniform(-60.0, 60.0, 3)
        # WHEN both the plain-float law and the numpy transcription of (24) compute τ_b
        got = PaperBaseline(tuple(j), kq, kw).torque(tuple(q), tuple(w), tuple(qc), tuple(wc),
                                                     tuple(wcd))
        want = law_numpy(j, kq, kw, q, w, qc, wc, wcd)
        worst = max(worst, float(np.max(np.abs(np.array(got) - want)
                                        / (np.max(np.abs(want)) + 1e-300))))
    # THEN they agree to rounding: relative error (to the largest component) below 1e-14
    # (median ~1e-16, worst ~4e-15 over 2000 samples)
    assert worst < 1e-14, worst


def test_baseline_is_feed_forward_only_on_the_command():
    # GIVEN the body exactly on the command (q = q_c, ω = R_BC ω_C), ω̇_C given
    law = PaperBaseline(J, KQ, KW)
    q = quat.from_euler_zyx(0.3, -0.2, 0.4)
    w_c = (0.5, -0.4, 0.3)
    wd_c = (2.0, 1.0, -3.0)
    # WHEN the torque is computed
    tau = law.torque(q, w_c, q, w_c, wd_c)
    # THEN τ = ω × J ω + J (ω̇_C − ω × ω_C) = ω × Jω + J ω̇_C (ω ∥ ω_C), no feedback part
    g = _cross(w_c, tuple(J[i] * w_c[i] for i in range(3)))
    assert np.allclose(tau, [g[i] + J[i] * wd_c[i] for i in range(3)], atol=1e-15)
    assert np.allclose(law.log_e, 0.0, atol=1e-15) and np.allclose(law.omega_bc, 0, atol=1e-15)


# -- convergence grid (PX4 AttitudeControlTest style) --------------------------------------
def _grid_attitudes() -> list[quat.Quat]:
    rad = math.radians
    return [
        quat.IDENTITY,
        quat.from_axis_angle((1, 0, 0), rad(179.0)),
        quat.from_axis_angle((0, 1, 0), rad(-179.0)),
        quat.from_axis_angle((0, 0, 1), rad(179.0)),
        quat.from_axis_angle((1, 1, 1), rad(120.0)),
        quat.from_euler_zyx(rad(30), rad(-60), rad(100)),
        quat.from_euler_zyx(rad(-150), rad(20), rad(-45)),
        quat.from_axis_angle((0.2, -0.7, 0.4), rad(90.0)),
    ]


def _lyapunov(law: PaperBaseline) -> float:
    """(26) with (8) corrected: V = ¼ k_q ‖q_e‖² + ½ ‖ω_BC‖² = k_q |log_v q_e⁺|² + ½ ‖ω_BC‖²."""
    return law.k_q * sum(x * x for x in law.log_e) + 0.5 * sum(x * x for x in law.omega_bc)


def _printed_lyapunov(law: PaperBaseline) -> float:
    """(26) as printed: ½ k_q ‖q_e‖² + ½ ‖ω_BC‖²."""
    return 2.0 * law.k_q * sum(x * x for x in law.log_e) + 0.5 * sum(
        x * x for x in law.omega_bc)


def _fly_case(start: quat.Quat, goal: quat.Quat, switch) -> dict:
    law = PaperBaseline(J, KQ, KW, switch)
    dt = 2e-3
    zero = (0.0, 0.0, 0.0)

    def tau_fn(q, w):
        return law.torque(q, w, goal, zero, zero)

    q, w = start, zero
    tau_fn(q, w)
    v0 = _lyapunov(law)
    d0 = quat.angle_between(goal, q)
    vs, vps, ds = [v0], [_printed_lyapunov(law)], [d0]
    for _ in range(750):
        q, w = _rk4(q, w, tau_fn, dt)
        q = tuple(-x for x in q)  # the same rotation, the other representation
        tau_fn(q, w)
        vs.append(_lyapunov(law))
        vps.append(_printed_lyapunov(law))
        ds.append(quat.angle_between(goal, q))
    return {"v": np.array(vs), "vp": np.array(vps), "d": np.array(ds), "d0": d0}


@pytest.fixture(scope="module", params=["memoryless", "hysteretic"])
def grid(request):
    atts = _grid_attitudes()
    cases = []
    for start, goal in itertools.product(atts, atts):
        switch = HystereticSwitch(0.2) if request.param == "hysteretic" else None
        cases.append(_fly_case(start, goal, switch))
    return cases


def test_grid_has_64_pairs_with_179_degree_errors(grid):
    # GIVEN the 8 x 8 grid  THEN 64 cases, some of them starting 179° away
    assert len(grid) == 64
    assert max(c["d0"] for c in grid) > math.radians(178.9)


def test_grid_lyapunov_never_increases(grid):
    # GIVEN every start/goal pair, the sign of q flipped every tick
    # WHEN the nominal closed loop (25) is flown  THEN V (26, corrected) never increases
    for c in grid:
        v = c["v"]
        assert np.all(np.diff(v) <= 1e-12 * max(v[0], 1e-9))


def test_grid_every_case_converges(grid):
    # THEN every case ends within 1e-4 rad of its goal after 1.5 s
    for c in grid:
        assert c["d"][-1] < 1e-4


def test_grid_never_unwinds(grid):
    # THEN the error angle never grows beyond where it started: the body takes the short
    # way even from 179° (with ω_BC(0) = 0 the motion is an eigenaxis rotation)
    for c in grid:
        assert c["d"].max() <= c["d0"] + 1e-9


def test_printed_lyapunov_function_is_not_monotone(grid):
    # GIVEN the printed V = ½ k_q ‖q_e‖² + ½‖ω_BC‖² of (26) (errata note 4 on (8))
    # THEN on some case it increases along the very same trajectories
    assert any(np.any(np.diff(c["vp"]) > 1e-6 * c["vp"][0]) for c in grid if c["vp"][0] > 0)


# -- trajectory generator ------------------------------------------------------------------
def test_generator_eigenaxis_motion_follows_eq21():
    # GIVEN a rest-to-rest reference step of 1 rad about a fixed axis
    w0, d, dt = 22.0, 1.6, 1e-4
    gen = TrajectoryGenerator(w0, d, dt)
    axis = (0.6, 0.0, 0.8)
    gen.reset(quat.from_axis_angle(axis, 1.0))
    q_r = quat.IDENTITY
    # WHEN stepped for 0.4 s
    alphas = []
    for _ in range(4000):
        cmd = gen.step(q_r)
        alphas.append(2.0 * float(np.dot(quat.log_v(quat.positive(cmd.q_c)), axis)))
    # THEN α = 2 log_v(q̄_r q_c) obeys α̈ + 2Dω0 α̇ + ω0² α = 0, α(0) = 1, α̇(0) = 0 (21)
    t = np.arange(4000) * dt
    r = math.sqrt(d * d - 1.0)
    s1, s2 = -w0 * (d - r), -w0 * (d + r)
    exact = (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)
    assert np.max(np.abs(np.array(alphas) - exact)) < 2e-3


def test_generator_takes_the_short_way():
    # GIVEN references 170° and 190° (= −170°) about z from the identity
    for deg, sign in ((170.0, 1.0), (190.0, -1.0)):
        gen = TrajectoryGenerator(22.0, 1.6, 1e-3)
        gen.reset(quat.IDENTITY)
        q_r = quat.from_axis_angle((0, 0, 1), math.radians(deg))
        # WHEN the command starts moving  THEN its rate points the short way round
        for _ in range(20):
            cmd = gen.step(q_r)
        assert sign * cmd.omega_c_rad_s[2] > 0.0


def test_generator_command_is_twice_differentiable_and_unit():
    # GIVEN a step of the reference
    gen = TrajectoryGenerator(22.0, 1.6, 1e-3)
    gen.reset(quat.IDENTITY)
    q_r = quat.from_euler_zyx(0.35, 0.0, 0.0)
    prev = None
    for _ in range(1500):
        cmd = gen.step(q_r)
        # THEN q_c stays unit, ω_c changes by ω̇_c Δt each tick (no jumps in the rate)
        assert quat.norm(cmd.q_c) == pytest.approx(1.0, abs=1e-14)
        if prev is not None:
            dw = np.subtract(cmd.omega_c_rad_s, prev.omega_c_rad_s)
            assert np.allclose(dw, np.multiply(prev.omega_c_dot_rad_s2, 1e-3), atol=1e-15)
        prev = cmd
    assert quat.angle_between(cmd.q_c, q_r) < 1e-4


def test_full_hedge_freezes_the_command():
    # GIVEN a hedge equal to the whole commanded acceleration (nothing achieved)
    gen = TrajectoryGenerator(22.0, 1.6, 1e-3)
    gen.reset(quat.IDENTITY)
    q_r = quat.from_euler_zyx(0.35, 0.0, 0.0)
    u = gen.acceleration(q_r, gen.q_c, gen.omega_c)
    # WHEN stepped with ν_h = u_c  THEN the command state does not move, while the
    # feed-forward handed out is still the unhedged u_c (Johnson & Calise)
    cmd = gen.step(q_r, u)
    assert cmd.omega_c_dot_rad_s2 == u
    assert gen.omega_c == (0.0, 0.0, 0.0)
    assert gen.q_c == pytest.approx(quat.IDENTITY, abs=1e-15)

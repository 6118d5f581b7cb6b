"""MRAC (paper §III-D2): projection, smelt petal (40)-(43), update laws (35) in the derived
form (paper_errata.md notes 1, 2, 5), the adaptive law (32) and the predictor (36)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.law.mrac import Mrac, MracGains, regressor, smelt_petal, smelt_petal_normal
from controller.law.params import DesignParams, theta_of_inertia
from controller.law.projection import euler_ball, euler_box, proj_ball, proj_scalar

D = DesignParams()
DT = 1e-3


# -- projection ------------------------------------------------------------------------------
def test_projection_never_leaves_the_box():
    # GIVEN a parameter in [−1, 2] driven by large random rates with coarse Euler steps
    rng = np.random.default_rng(11)
    theta = 0.5
    for y in rng.normal(0.0, 5000.0, 20000):
        # WHEN stepped with the projected rate
        theta = euler_box(theta, float(y), 1e-3, -1.0, 2.0, 0.1)
        # THEN it never leaves the box
        assert -1.0 <= theta <= 2.0


def test_projection_changes_nothing_inside_the_inner_set():
    # GIVEN a point in Ω₀ (f <= 0)  WHEN projected  THEN the rate passes unchanged
    assert proj_scalar(0.4, 7.0, -1.0, 2.0, 0.1) == 7.0
    assert proj_ball((0.1, 0.2), (3.0, -1.0), (0.0, 0.0), 1.0, 0.2) == (3.0, -1.0)


def test_projection_removes_the_outward_component_on_the_boundary():
    # GIVEN a point on the hard bound of a ball (f = 1) and an outward-pointing rate
    c = (0.0, 0.0, 0.0)
    theta = (0.6, 0.8, 0.0)
    y = (2.0, 1.0, -0.5)
    # WHEN projected
    p = proj_ball(theta, y, c, 1.0, 0.2)
    # THEN ∇fᵀ Proj = 0 (tangent), and inward rates are left alone
    assert np.dot(p, theta) == pytest.approx(0.0, abs=1e-14)
    assert proj_ball(theta, (-2.0, 0.0, 0.0), c, 1.0, 0.2) == (-2.0, 0.0, 0.0)
    assert np.linalg.norm(euler_ball(theta, y, 1.0, c, 1.0, 0.2)) <= 1.0 + 1e-15


def test_projection_property_of_the_lyapunov_proof():
    # GIVEN random θ in the box's annulus, rates y, and θ* inside Ω₀
    rng = np.random.default_rng(12)
    lo, hi, eps = -1.0, 1.0, 0.2
    r0 = 1.0 / math.sqrt(1.0 + eps)
    for theta, y, star in zip(rng.uniform(-1, 1, 500), rng.normal(0, 3, 500),
                              rng.uniform(-r0, r0, 500)):
        # WHEN projected  THEN (θ − θ*)(Proj(θ, y) − y) <= 0 (Lavretsky & Gibson)
        p = proj_scalar(float(theta), float(y), lo, hi, eps)
        assert (theta - star) * (p - y) <= 1e-15


# -- smelt petal -----------------------------------------------------------------------------
def test_smelt_petal_is_zero_for_every_physical_diagonal_inertia():
    # GIVEN random diagonal inertias that obey the triangle inequality (rigid bodies)
    rng = np.random.default_rng(13)
    n = 0
    while n < 2000:
        j = rng.uniform(1e-4, 1.0, 3)
        if j[0] + j[1] < j[2] or j[1] + j[2] < j[0] or j[0] + j[2] < j[1]:
            continue
        n += 1
        theta = theta_of_inertia(tuple(float(x) for x in j))
        # WHEN F (40) is evaluated  THEN it vanishes and Θ lies in the closed cube (38)
        assert smelt_petal(theta) == pytest.approx(0.0, abs=1e-12)
        assert all(abs(t) <= 1.0 + 1e-12 for t in theta)


def test_smelt_petal_normal_is_the_unit_gradient():
    # GIVEN a point inside the cube
    theta = (0.3, -0.5, 0.2)
    n = smelt_petal_normal(theta)
    # WHEN F is differentiated numerically  THEN n (42) is its unit gradient
    h = 1e-7
    grad = [(smelt_petal(tuple(t + h * (i == k) for k, t in enumerate(theta)))
             - smelt_petal(tuple(t - h * (i == k) for k, t in enumerate(theta)))) / (2 * h)
            for i in range(3)]
    assert np.allclose(n, np.array(grad) / np.linalg.norm(grad), atol=1e-8)
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-15)


def _mrac(**gains) -> Mrac:
    return Mrac(D, MracGains(**gains), DT)


def test_smelt_petal_pull_moves_theta_onto_sigma():
    # GIVEN Θ̂ off the petal, no tracking error, only the pull k_F (43)
    m = _mrac(k_f=5.0, sigma_theta=0.0)
    m.theta_hat[:] = [0.5, 0.4, 0.3]
    f0 = smelt_petal(tuple(m.theta_hat))
    # WHEN the update runs for 1 s
    for _ in range(1000):
        m.observe(tuple(m.omega_m))
    # THEN |F| decreases monotonically toward 0 (derived sign, errata note 1)
    f1 = smelt_petal(tuple(m.theta_hat))
    assert abs(f1) < 0.05 * abs(f0)


def test_printed_sign_of_the_pull_pushes_away_from_sigma():
    # GIVEN the production update with k_F = −5: the printed "−k_F F n" inside −Γ Proj of (43)
    # is the implemented (derived) form with k_F negated; the same start as above
    m = _mrac(k_f=-5.0, sigma_theta=0.0)
    m.theta_hat[:] = [0.5, 0.4, 0.3]
    f0 = smelt_petal(tuple(m.theta_hat))
    # WHEN the update runs for 0.2 s with no tracking error (only the pull acts)
    for _ in range(200):
        m.observe(tuple(m.omega_m))
    # THEN |F| grows: the printed sign fails, which is why the derived form is implemented
    # (were the production law the printed form, k_F < 0 would pull onto Σ and this fails)
    assert abs(smelt_petal(tuple(m.theta_hat))) > abs(f0)


def test_e_modification_pulls_toward_design_values():
    # GIVEN estimates away from their design values and a constant error e, Φ = 0, τ* = 0
    m = _mrac(gamma_theta=1.0, gamma_ell=1.0, gamma_tau=0.0, sigma_theta=5.0, sigma_ell=5.0,
              k_f=0.0)
    m.theta_hat[:] = [m.theta_d[0] + 0.1, m.theta_d[1] - 0.1, 0.1]
    m.ell[:] = [1.5, 0.6, 1.2]
    m._tau_star_prev = (0.0, 0.0, 0.0)
    m.omega_m[:] = [0.5, 0.0, 0.0]  # e = ω^m − ω = (0.5, 0, 0), ‖e‖ = 0.5; Φ(0) = 0
    d0 = [abs(t - d) for t, d in zip(m.theta_hat, m.theta_d)] + [abs(x - 1) for x in m.ell]
    # WHEN one update runs
    m.observe((0.0, 0.0, 0.0))
    d1 = [abs(t - d) for t, d in zip(m.theta_hat, m.theta_d)] + [abs(x - 1) for x in m.ell]
    # THEN every estimate moved toward its design value (errata note 1)
    assert all(b < a for a, b in zip(d0, d1))


def test_printed_e_modification_pushes_away_from_design_values():
    # GIVEN the production update with σ_Θ = σ_Λ = −5: the printed (35),
    # Θ̂̇ = −Γ(Φ e − σ‖e‖(Θ̂ − Θ_D)), is the implemented (derived) form with σ negated; the
    # start of the test above (estimates off their design values, e = (0.5, 0, 0), Φ = 0, τ* = 0)
    m = _mrac(gamma_theta=1.0, gamma_ell=1.0, gamma_tau=0.0, sigma_theta=-5.0, sigma_ell=-5.0,
              k_f=0.0)
    m.theta_hat[:] = [m.theta_d[0] + 0.1, m.theta_d[1] - 0.1, 0.1]
    m.ell[:] = [1.5, 0.6, 1.2]
    m._tau_star_prev = (0.0, 0.0, 0.0)
    m.omega_m[:] = [0.5, 0.0, 0.0]
    d0 = [abs(t - d) for t, d in zip(m.theta_hat, m.theta_d)] + [abs(x - 1) for x in m.ell]
    # WHEN one update runs
    m.observe((0.0, 0.0, 0.0))
    d1 = [abs(t - d) for t, d in zip(m.theta_hat, m.theta_d)] + [abs(x - 1) for x in m.ell]
    # THEN every estimate moved away from its design value: the printed form fails (errata
    # note 1); were the production law the printed form, σ < 0 would pull and this fails
    assert all(b > a for a, b in zip(d0, d1))


def test_lambda_hat_stays_positive_definite():
    # GIVEN an adversarial error that drives Λ̂ down hard
    m = _mrac(gamma_ell=50.0)
    m._tau_star_prev = (1.0, 1.0, 1.0)
    for _ in range(5000):
        # WHEN updated with e of the sign that lowers ℓ (ℓ̇ = −γ λ_D τ* e)
        m.omega_m[:] = [0.5, 0.5, 0.5]
        m._tau_star_prev = (1.0, 1.0, 1.0)
        m.observe((0.0, 0.0, 0.0))
        # THEN ℓ never leaves [ℓ_min, ℓ_max]: Λ̂ ≻ 0
        assert all(0.25 <= x <= 3.0 for x in m.ell)
    assert min(m.ell) == pytest.approx(0.25)


def test_theta_hat_stays_in_the_cube():
    # GIVEN a strong regressor driving Θ̂ outward
    m = _mrac(gamma_theta=500.0, k_f=0.0, sigma_theta=0.0)
    for _ in range(3000):
        m.omega_m[:] = [3.0, -3.0, 3.0]
        # WHEN updated at ω = (2, 2, 2) (Φ = −(4, 4, 4))
        m.observe((2.0, 2.0, 2.0))
        # THEN |θ̂_i| <= θ_max < 1 (38)
        assert all(abs(t) <= 0.98 for t in m.theta_hat)


def test_each_update_is_an_euler_step_of_the_projected_rate():
    # GIVEN an error e and regressor Φ (no σ-modification, no pull: the rates do not depend
    # on the estimates) and every estimate inside the projection's annulus on the side its
    # rate pushes toward: the case where Proj changes the rate
    g = MracGains(gamma_theta=40.0, gamma_ell=20.0, gamma_tau=500.0, k_f=0.0, eps=0.2,
                  sigma_theta=0.0, sigma_ell=0.0, sigma_tau=0.0)
    m = Mrac(D, g, DT)
    m._tau_star_prev = (0.02, 0.03, -0.01)
    m.omega_m[:] = [1.1, 2.3, -0.9]
    w = (2.0, -1.5, 0.5)
    e = [m.omega_m[i] - w[i] for i in range(3)]
    phi = (-w[1] * w[2], -w[0] * w[2], -w[0] * w[1])
    r_th = [-g.gamma_theta * (phi[i] * e[i] + 0.0 + 0.0) for i in range(3)]
    r_ell = [-g.gamma_ell * (D.lambda_D[i] * m._tau_star_prev[i] * e[i] + 0.0)
             for i in range(3)]
    r_tau = [-g.gamma_tau * (e[i] + 0.0) for i in range(3)]
    m.theta_hat[:] = [math.copysign(0.95, r) for r in r_th]
    m.ell[:] = [2.9 if r > 0 else 0.27 for r in r_ell]
    m.tau_d_hat[:] = [math.copysign(58.5, r) for r in r_tau]
    start = (list(m.theta_hat), list(m.ell), list(m.tau_d_hat))
    # WHEN one update runs
    m.observe(w)
    # THEN each estimate is clip(x + Δt Proj(x, rate)) with the scalar projection of
    # controller.law.projection, bit for bit, and the projection did change every rate
    bounds = ((-g.theta_max, g.theta_max), (g.ell_min, g.ell_max), (-g.tau_d_max, g.tau_d_max))
    got = (m.theta_hat, m.ell, m.tau_d_hat)
    for x0, rates, (lo, hi), x1 in zip(start, (r_th, r_ell, r_tau), bounds, got):
        for i in range(3):
            p = proj_scalar(x0[i], rates[i], lo, hi, g.eps)
            assert abs(p) < abs(rates[i])
            assert x1[i] == min(max(x0[i] + DT * p, lo), hi)


def test_adaptive_law_equals_baseline_at_design_values():
    # GIVEN estimates at their design values
    m = _mrac()
    m.observe((0.3, -0.2, 0.1))
    tau_b = (0.123, -0.456, 0.0789)
    m.theta_hat[:] = list(m.theta_d)
    m.ell[:] = [1.0, 1.0, 1.0]
    m.tau_d_hat[:] = [0.0, 0.0, 0.0]
    # WHEN (32) is evaluated  THEN τ_c = τ_b bit for bit
    assert m.control(tau_b) == tau_b


def test_adaptive_law_inverts_lambda_hat():
    # GIVEN Λ̂ = ℓ Λ_D with ℓ = 0.5, τ̂_d ≠ 0, Θ̂ = Θ_D
    m = _mrac()
    m.observe((0.0, 0.0, 0.0))
    m.ell[:] = [0.5, 0.5, 0.5]
    m.tau_d_hat[:] = [10.0, 0.0, 0.0]
    tau_b = (0.1, 0.0, 0.0)
    # WHEN (32) in the errata-5 form is evaluated
    tau_c = m.control(tau_b)
    # THEN Λ̂ τ_c = J_D⁻¹ τ_b − τ̂_d: the plant with Λ = Λ̂ and τ_d = τ̂_d gets J_D⁻¹ τ_b
    lam_hat = m.lambda_hat
    assert lam_hat[0] * tau_c[0] == pytest.approx(D.lambda_D[0] * tau_b[0] - 10.0, rel=1e-12)


def _open_loop(m: Mrac, lam_true, tau_d_true, steps, torque):
    """Plant ω̇ = Θ Φ + Λ τ + τ_d (28), Euler at DT, driven by torque(k); MRAC adapting."""
    theta_true = D.theta_D
    w = [0.0, 0.0, 0.0]
    for k in range(steps):
        m.observe(tuple(w))
        tau = torque(k)
        m.predict(tau)
        phi = regressor(tuple(w))
        w = [w[i] + DT * (theta_true[i] * phi[i] + lam_true[i] * tau[i] + tau_d_true[i])
             for i in range(3)]
    return w


def test_predictor_error_stays_zero_for_an_exact_model():
    # GIVEN a plant equal to the design model (Λ = Λ_D, τ_d = 0) and exact hedging
    m = _mrac()
    m.reset((0.0, 0.0, 0.0))
    # WHEN driven by a rich torque for 2 s
    _open_loop(m, D.lambda_D, (0.0, 0.0, 0.0), 2000,
               lambda k: (0.05 * math.sin(0.01 * k), 0.03 * math.cos(0.013 * k), 0.004))
    # THEN e = ω^m − ω stays at round-off and the estimates do not move (note 2, 6)
    assert max(abs(x) for x in m.e) < 1e-12
    assert m.ell == [1.0, 1.0, 1.0]
    assert max(abs(x) for x in m.tau_d_hat) < 1e-9


def test_disturbance_estimate_converges_to_the_true_disturbance():
    # GIVEN a constant angular-acceleration disturbance τ_d = (15, −8, 2) rad/s²
    m = _mrac(gamma_ell=0.0, gamma_theta=0.0)
    m.reset((0.0, 0.0, 0.0))
    # WHEN the plant is driven with zero torque for 2 s (error dynamics of errata note 2)
    _open_loop(m, D.lambda_D, (15.0, -8.0, 2.0), 2000, lambda k: (0.0, 0.0, 0.0))
    # THEN τ̂_d converges to it (ė = −k_e e + τ̃_d, τ̂̇_d = −γ_τ e)
    assert np.allclose(m.tau_d_hat, (15.0, -8.0, 2.0), atol=0.05)


def test_effectiveness_estimate_converges_under_excitation():
    # GIVEN a true effectiveness Λ = 0.46 Λ_D (the paper's rough design) and no disturbance
    m = _mrac(gamma_tau=0.0, gamma_theta=0.0)
    m.reset((0.0, 0.0, 0.0))
    lam = tuple(0.46 * x for x in D.lambda_D)
    # WHEN driven by a persistently exciting torque for 4 s
    _open_loop(m, lam, (0.0, 0.0, 0.0), 4000,
               lambda k: (0.2 * math.sin(0.02 * k), 0.2 * math.cos(0.017 * k),
                          0.3 * math.sin(0.011 * k)))
    # THEN ℓ = Λ̂/Λ_D converges to 0.46 on every axis
    assert np.allclose(m.ell, 0.46, atol=0.01)


def test_predictor_error_decays_at_rate_k_e():
    # GIVEN exact estimates and an initial predictor error e0 (errata note 2: ė = −k_e e)
    m = _mrac(k_e=30.0, gamma_tau=0.0, gamma_ell=0.0, gamma_theta=0.0)
    m.reset((0.0, 0.0, 0.0))
    m.omega_m[:] = [0.4, 0.0, 0.0]
    # WHEN 50 ms pass with zero torque
    _open_loop(m, D.lambda_D, (0.0, 0.0, 0.0), 51, lambda k: (0.0, 0.0, 0.0))
    # THEN e has decayed as (1 − k_e Δt)^k ≈ e^{−k_e t}
    assert m.e[0] == pytest.approx(0.4 * (1 - 30.0 * DT) ** 50, rel=1e-9)


def test_k_e_must_be_positive():
    # GIVEN k_e = 0 (the predictor (36) is then unstable, errata note 2)
    # WHEN an MRAC is built  THEN it is refused with a message naming k_e
    with pytest.raises(ValueError, match="k_e"):
        Mrac(D, MracGains(k_e=0.0), DT)


def test_new_bounds_clip_the_estimates():
    # GIVEN Λ̂/Λ_D at 2.5  WHEN the upper bound is lowered to 2 in flight (parameter set)
    m = _mrac()
    m.ell[:] = [2.5, 1.0, 0.5]
    m.set_gains(MracGains(ell_max=2.0, ell_min=0.6))
    # THEN the estimates are moved into the new box at once
    assert m.ell == [2.0, 1.0, 0.6]

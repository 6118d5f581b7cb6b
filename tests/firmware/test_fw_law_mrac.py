"""The C law's MRAC pieces (firmware/law/mrac.c, projection.c) against the analytic cases of
tests/controller/test_ctl_mrac.py: F(Θ) = 0 on every physical inertia, the projection's
properties, the derived signs of (35)/(43), and one update step equal to the Python law's to
float32 precision."""

from __future__ import annotations

import numpy as np
from fw_law import F3, MracGainsC, MracState, fa

from controller.law.mrac import Mrac, MracGains
from controller.law.params import DesignParams
from controller.law.projection import box_terms, proj_box


def _theta(lib, j) -> tuple[float, ...]:
    out = F3()
    lib.design_theta_of_inertia(fa(j), out)
    return tuple(out)


def test_smelt_petal_is_zero_for_every_physical_diagonal_inertia(law_lib):
    # GIVEN random principal inertias that obey the triangle inequality
    rng = np.random.default_rng(7)
    n = 0
    while n < 300:
        j = rng.uniform(1e-3, 1.0, size=3)
        if j[0] + j[1] < j[2] or j[1] + j[2] < j[0] or j[0] + j[2] < j[1]:
            continue
        n += 1
        th = _theta(law_lib, j)
        # THEN Θ of (27) lies on Σ: F(Θ) = 0 (40), to float32 round-off of O(1) terms
        assert abs(law_lib.mrac_smelt_petal(fa(th))) < 1e-6
        nv = F3()
        law_lib.mrac_smelt_petal_normal(fa(th), nv)
        g = np.array([1 + th[1] * th[2], 1 + th[0] * th[2], 1 + th[0] * th[1]])
        assert np.allclose(nv[:], g / np.linalg.norm(g), atol=3e-7)


def test_projection_never_leaves_the_box_and_matches_the_python_operator(law_lib):
    # GIVEN random estimates and rates around a box [lo, hi]
    rng = np.random.default_rng(5)
    lo, hi, eps = 0.25, 3.0, 0.1
    b = box_terms(lo, hi, eps)
    for _ in range(2000):
        th = float(np.float32(rng.uniform(lo, hi)))
        y = float(np.float32(rng.normal(scale=50.0)))
        p = law_lib.proj_scalar(th, y, lo, hi, eps)
        # THEN the C operator is the Python one to float32 precision
        assert abs(p - proj_box(th, y, b)) <= 1e-5 * (1 + abs(y))
        # and the property of the Lyapunov proof holds: (θ − θ*)(Proj − y) <= 0, θ* in Ω0
        for th_star in (1.0, 1.3, 2.0):
            assert (th - th_star) * (p - y) <= 1e-6 * abs(y)
        # and an Euler step, however large, stays inside [lo, hi]
        assert lo <= law_lib.proj_euler_box(th, y, 1.0, lo, hi, eps) <= hi
    # inside the inner set nothing changes
    assert law_lib.proj_scalar(1.6, 7.0, lo, hi, eps) == np.float32(7.0)


def _mrac(lib, j, **kw) -> MracState:
    g = MracGains(**kw)
    s = MracState()
    assert lib.mrac_init(s, fa(j), MracGainsC(*g), 1e-3)
    return s


def test_smelt_petal_pull_moves_theta_onto_sigma(law_lib):
    # GIVEN Θ̂ off Σ, no error (e = 0, Φ = 0): only the pull k_F F n acts
    s = _mrac(law_lib, (6.5e-3, 6.5e-3, 1.2e-2), k_f=50.0, sigma_theta=0.0)
    s.theta_hat[:] = (0.6, -0.4, 0.3)
    f0 = law_lib.mrac_smelt_petal(s.theta_hat)
    for _ in range(200):
        law_lib.mrac_observe(s, fa((0.0, 0.0, 0.0)))
    # THEN |F(Θ̂)| shrinks (the derived sign of (43); the printed one pushes away)
    assert abs(law_lib.mrac_smelt_petal(s.theta_hat)) < 0.5 * abs(f0)


def test_e_modification_pulls_toward_design_values(law_lib):
    # GIVEN ℓ above 1 and a predictor error with Φ = 0, τ* = 0 (only the σ|e| term acts)
    s = _mrac(law_lib, (6.5e-3, 6.5e-3, 1.2e-2), sigma_ell=5.0, gamma_tau=0.0)
    law_lib.mrac_idle(s, fa((0.0, 0.0, 0.0)), fa((0.0, 0.0, 0.0)))
    s.ell[:] = (2.0, 2.0, 2.0)
    s.omega_m[:] = (0.5, 0.0, 0.0)
    law_lib.mrac_observe(s, fa((0.0, 0.0, 0.0)))
    # THEN ℓ moves toward 1 (the printed "−σ|e|(Λ̂ − Λ_D)" with the outer −Γ pushes away)
    assert all(v < 2.0 for v in s.ell)


def test_one_update_equals_the_python_law(law_lib):
    # GIVEN the same gains, state and plant rate in C and in Python (rough design J_D)
    design = DesignParams(inertia_kg_m2=(3.9e-3, 3.9e-3, 7.2e-3))
    py = Mrac(design, MracGains(), 1e-3)
    c = _mrac(law_lib, design.inertia_kg_m2)
    rng = np.random.default_rng(2)
    w = (0.0, 0.0, 0.0)
    tau = (0.0, 0.0, 0.0)
    for _ in range(300):
        # WHEN both see the same rates and hedged torques for 300 ticks
        w = tuple(float(np.float32(x)) for x in rng.normal(scale=2.0, size=3))
        py.observe(w)
        law_lib.mrac_observe(c, fa(w))
        tau_b = tuple(float(np.float32(x)) for x in rng.normal(scale=0.2, size=3))
        tc_py = py.control(tau_b)
        tc_c = F3()
        law_lib.mrac_control(c, fa(tau_b), tc_c)
        assert np.allclose(tc_c[:], tc_py, rtol=1e-4, atol=1e-6)
        tau = tuple(float(np.float32(x)) for x in tc_py)
        py.predict(tau)
        law_lib.mrac_predict(c, fa(tau))
    # THEN the estimates agree to float32 accumulation over the run (relative 1e-4)
    assert np.allclose(c.theta_hat[:], py.theta_hat, atol=1e-4)
    assert np.allclose(c.ell[:], py.ell, rtol=1e-4)
    assert np.allclose(c.tau_d_hat[:], py.tau_d_hat, atol=1e-3)
    assert np.allclose(c.omega_m[:], py.omega_m, atol=1e-4)

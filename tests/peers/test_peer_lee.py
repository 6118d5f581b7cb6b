"""Lee-Leok-McClamroch geometric control (controller.peers.lee): the errors e_R, e_Ω against
hand-computed cases, the gain matching, the exact closed loop on the nominal rigid body, the
64-pair convergence grid and the 20° step through allocation and motor lag (beside the
paper's baseline, whose bandwidth it matches)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from peer_loops import DESIGN, fly_rigid, fly_step, grid_attitudes

from controller.law import quat
from controller.law.baseline import PaperBaseline
from controller.law.trajectory import TrajectoryGenerator
from controller.peers.lee import LEE_PARAM_SPECS, LeeGains, LeeGeometric, lee_gains

R = math.radians
J = DESIGN.inertia_kg_m2
ZERO = (0.0, 0.0, 0.0)


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def test_attitude_error_is_sin_theta_times_the_axis():
    # GIVEN the body rolled 30° from a level command
    law = LeeGeometric(DESIGN)
    q = quat.from_axis_angle((1, 0, 0), R(30.0))
    # WHEN the torque is computed  THEN e_R = ½(R_dᵀR − RᵀR_d)^∨ = (sin 30°, 0, 0)
    law.torque(q, ZERO, quat.IDENTITY, ZERO, ZERO)
    assert law.e_R == pytest.approx((0.5, 0.0, 0.0), abs=1e-15)


def test_attitude_error_matches_the_matrix_definition_and_ignores_the_sign():
    # GIVEN an arbitrary attitude and command, q in both signs
    law = LeeGeometric(DESIGN)
    q = quat.from_euler_zyx(R(40), R(-70), R(120))
    q_c = quat.from_euler_zyx(R(-20), R(35), R(-60))
    r = np.array(quat.dcm(q))
    rd = np.array(quat.dcm(q_c))
    m = 0.5 * (rd.T @ r - r.T @ rd)
    expected = (m[2, 1], m[0, 2], m[1, 0])
    for qq in (q, tuple(-x for x in q)):
        law.torque(qq, ZERO, q_c, ZERO, ZERO)
        # THEN e_R is the vee of the skew part of R_dᵀR, whichever sign q has
        assert law.e_R == pytest.approx(expected, abs=1e-14)


def test_rate_error_subtracts_the_command_rate_in_body_components():
    # GIVEN a command yawed 90° rolling at 1 rad/s about its own x axis, the body level
    law = LeeGeometric(DESIGN)
    q_c = quat.from_axis_angle((0, 0, 1), R(90.0))
    w = (0.2, 0.3, -0.1)
    law.torque(quat.IDENTITY, w, q_c, (1.0, 0.0, 0.0), ZERO)
    # THEN Rᵀ R_d Ω_d = the command's x axis in body = (0, 1, 0): e_Ω = ω − (0, 1, 0)
    assert law.e_W == pytest.approx((0.2, -0.7, -0.1), abs=1e-15)


def test_on_the_command_the_torque_is_the_feed_forward_only():
    # GIVEN the body exactly on a moving command (q = q_c, ω = ω_c), ω̇_c given
    law = LeeGeometric(DESIGN)
    q = quat.from_euler_zyx(R(20), R(-10), R(50))
    w_c, wd_c = (0.5, -0.4, 0.3), (2.0, 1.0, -3.0)
    tau = law.torque(q, w_c, q, w_c, wd_c)
    # THEN M = Ω × JΩ + J ω̇_c (Ω̂ Ω_d = 0): no feedback part
    g = _cross(w_c, tuple(J[i] * w_c[i] for i in range(3)))
    assert tau == pytest.approx(tuple(g[i] + J[i] * wd_c[i] for i in range(3)), abs=1e-15)


def test_gains_match_the_papers_bandwidth():
    # GIVEN the default ω_n, ζ  THEN k_R = J ω_n², k_Ω = 2ζω_n J, and they equal the small-
    # angle stiffness and damping of the paper's (24) with k_q = 300, k_ω = 17: J k_q / 2
    # (log_v is half the angle) and J k_ω, within 0.05 %
    law = LeeGeometric(DESIGN)
    for i in range(3):
        assert law.k_R[i] == pytest.approx(J[i] * 12.25 ** 2, rel=1e-12)
        assert law.k_W[i] == pytest.approx(2 * 0.694 * 12.25 * J[i], rel=1e-12)
        assert law.k_R[i] == pytest.approx(J[i] * 300.0 / 2.0, rel=5e-4)
        assert law.k_W[i] == pytest.approx(J[i] * 17.0, rel=5e-4)


def test_parameter_defaults_are_the_dataclass_defaults():
    defaults = {s.name: s.default for s in LEE_PARAM_SPECS}
    assert lee_gains(defaults.__getitem__) == LeeGains()


@pytest.mark.parametrize("wn, zeta", [(0.0, 0.7), (12.0, -1.0), (math.inf, 0.7)])
def test_bad_gains_are_refused(wn, zeta):
    with pytest.raises(ValueError, match="LeeGains"):
        LeeGains(wn, zeta)


def test_nominal_closed_loop_is_the_matched_second_order_system():
    # GIVEN J = J_D, a 3-axis command from the generator and a cross-axis body rate
    dt = 1e-3
    law = LeeGeometric(DESIGN)
    gen = TrajectoryGenerator(22.0, 1.6, dt)
    gen.reset(quat.IDENTITY)
    q_r = quat.from_euler_zyx(0.5, -0.3, 1.0)
    q, w = quat.IDENTITY, (0.0, 1.5, -1.0)
    from peer_loops import _rigid_step

    rows = []
    for _ in range(800):
        q_c, w_c, wd_c = gen.step(q_r)
        tau = law.torque(q, w, q_c, w_c, wd_c)
        rows.append((law.e_W, law.e_R))
        q, w = _rigid_step(q, w, tau, dt)
    ew = np.array([r[0] for r in rows])
    er = np.array([r[1] for r in rows])
    # WHEN flown  THEN ė_Ω = −ω_n² e_R − 2ζω_n e_Ω to within 0.1 rad/s² RMS (the 1 kHz ZOH),
    # against an RMS ė_Ω of several rad/s²
    dew = (ew[2:] - ew[:-2]) / (2 * dt)
    rhs = -12.25 ** 2 * er[1:-1] - 2 * 0.694 * 12.25 * ew[1:-1]
    assert np.sqrt(np.mean(np.sum((dew - rhs) ** 2, axis=1))) < 0.1
    assert np.sqrt(np.mean(np.sum(dew ** 2, axis=1))) > 3.0


def _lyapunov(law: LeeGeometric, q, goal) -> float:
    """V = ½|e_Ω|² + ω_n² Ψ with Ψ = ½ tr(I − R_dᵀR) = 1 − cos θ (θ the error angle). For
    J_D = J the closed loop ė_Ω = −ω_n² e_R − 2ζω_n e_Ω and Ψ̇ = e_R·e_Ω (Lee et al.) give
    V̇ = −2ζω_n |e_Ω|² ≤ 0."""
    wn = law.gains.wn_rad_s
    ew = law.e_W
    theta = quat.angle_between(goal, q)
    return 0.5 * (ew[0] ** 2 + ew[1] ** 2 + ew[2] ** 2) + wn * wn * (1.0 - math.cos(theta))


@pytest.fixture(scope="module")
def grid():
    atts = grid_attitudes()
    return [fly_rigid(LeeGeometric(DESIGN), s, g, 1e-3, 3.5,
                      lambda law, q, g=g: _lyapunov(law, q, g))
            for s, g in itertools.product(atts, atts)]


def test_grid_has_64_pairs_with_179_degree_errors(grid):
    assert len(grid) == 64
    assert max(r.d0 for r in grid) > R(178.9)


def test_grid_never_unwinds(grid):
    # GIVEN every pair, the sign of q flipped every tick (irrelevant on SO(3))
    # THEN the error angle never grows beyond where it started: the body leaves even 179°
    # the short way
    for r in grid:
        assert r.d.max() <= r.d0 + 1e-12


def test_grid_lyapunov_never_increases(grid):
    # THEN Lee's V = ½|e_Ω|² + ω_n²(1 − cos θ) never increases along every case (beyond the
    # 1 kHz zero-order hold's round-off, 1e-6 of its start)
    for r in grid:
        v = r.observed
        assert np.all(np.diff(v) <= 1e-6 * max(v[0], 1e-9))


def test_grid_every_case_converges(grid):
    # THEN every case ends within 1e-6 rad of its goal after 3.5 s (the slowest escape is
    # from 179°, where e_R = sin θ n is only 1.7 % of its 90° value)
    for r in grid:
        assert r.d[-1] < 1e-6


@pytest.fixture(scope="module")
def steps():
    return fly_step(LeeGeometric(DESIGN)), fly_step(PaperBaseline(J, 300.0, 17.0))


def test_step_response_overshoot_at_most_10_percent(steps):
    # GIVEN the 20° roll step through the generator, allocation and the 50 ms motor lag
    # THEN at most 10 % overshoot (measured 3.4 %), 90 % within 0.22 s, on 20° at 1.5 s
    lee, _ = steps
    assert lee.overshoot_pct(20.0) <= 10.0
    assert lee.rise_s(20.0) <= 0.22
    assert abs(lee.roll_deg[-1] - 20.0) < 0.1


def test_step_response_equals_the_papers_baseline_at_matched_bandwidth(steps):
    # THEN with errors of a few degrees to q_c (sin θ ≈ 2 log_v), Lee's law and the paper's
    # baseline fly the same step to within 0.05°
    lee, paper = steps
    assert np.max(np.abs(lee.roll_deg - paper.roll_deg)) < 0.05

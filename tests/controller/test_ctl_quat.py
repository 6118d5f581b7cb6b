"""Quaternion and SO(3) math (paper eqs. 1-8, 44-46): identities, round trips, precision."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from controller.law import quat

RNG_SEED = 20240611


def _random_quats(n: int, seed: int = RNG_SEED) -> list[quat.Quat]:
    rng = np.random.default_rng(seed)
    out = []
    for v in rng.standard_normal((n, 4)):
        v = v / np.linalg.norm(v)
        out.append(tuple(float(x) for x in v))
    return out


def _close(a, b, tol=1e-12) -> bool:
    return all(abs(x - y) <= tol for x, y in zip(a, b))


def _matmul(a, b):
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3))
                 for i in range(3))


def test_product_is_associative_with_identity():
    # GIVEN random unit quaternions
    qs = _random_quats(30)
    for a, b, c in zip(qs[0::3], qs[1::3], qs[2::3]):
        # WHEN multiplied in both groupings (eq. 2), and with the identity
        left = quat.mul(quat.mul(a, b), c)
        right = quat.mul(a, quat.mul(b, c))
        # THEN they agree, and q_id is neutral on both sides
        assert _close(left, right, 1e-14)
        assert _close(quat.mul(a, quat.IDENTITY), a, 0.0)
        assert _close(quat.mul(quat.IDENTITY, a), a, 0.0)


def test_conjugate_is_the_inverse_of_a_unit_quaternion():
    # GIVEN unit quaternions, and one of length 2
    for q in _random_quats(20):
        # WHEN multiplied by the conjugate
        # THEN the product is the identity, and inverse() equals conj() for unit length
        assert _close(quat.mul(q, quat.conj(q)), quat.IDENTITY, 1e-15)
        assert _close(quat.inverse(q), quat.conj(q), 1e-15)
    q2 = (2.0, 0.0, 0.0, 0.0)
    assert quat.inverse(q2) == (0.5, -0.0, -0.0, -0.0)
    with pytest.raises(quat.QuaternionError):
        quat.inverse((0.0, 0.0, 0.0, 0.0))


def test_rotation_matrix_is_a_homomorphism_and_orthonormal():
    # GIVEN pairs of unit quaternions
    qs = _random_quats(20)
    for a, b in zip(qs[0::2], qs[1::2]):
        # WHEN their product is mapped by ρ (eq. 1)
        r_ab = quat.dcm(quat.mul(a, b))
        # THEN ρ(a ⊗ b) = ρ(a) ρ(b), and ρ is orthonormal with det +1
        prod = _matmul(quat.dcm(a), quat.dcm(b))
        assert np.allclose(r_ab, prod, atol=1e-14)
        r = np.array(quat.dcm(a))
        assert np.allclose(r.T @ r, np.eye(3), atol=1e-14)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)


def test_vector_rotation_matches_sandwich_product_and_matrix():
    # GIVEN a unit quaternion and a vector
    rng = np.random.default_rng(1)
    for q in _random_quats(20):
        v = tuple(float(x) for x in rng.standard_normal(3))
        # WHEN rotated by Ad_q (eq. 3) three ways
        sandwich = quat.mul(quat.mul(q, (0.0, *v)), quat.conj(q))
        by_matrix = np.array(quat.dcm(q)) @ np.array(v)
        by_rotate = quat.rotate(q, v)
        # THEN all agree; rotate_inv undoes rotate; -q rotates the same (double cover, eq. 4)
        assert abs(sandwich[0]) < 1e-14
        assert np.allclose(sandwich[1:], by_matrix, atol=1e-14)
        assert np.allclose(by_rotate, by_matrix, atol=1e-14)
        assert np.allclose(quat.rotate_inv(q, by_rotate), v, atol=1e-14)
        assert np.allclose(quat.rotate(tuple(-x for x in q), v), by_rotate, atol=1e-14)


def test_body_to_ned_convention():
    # GIVEN q_NB of a 90° yaw (nose east)
    q = quat.from_euler_zyx(0.0, 0.0, math.pi / 2)
    # WHEN the body x axis (forward) is rotated to NED
    fwd = quat.rotate(q, (1.0, 0.0, 0.0))
    # THEN it points east
    assert np.allclose(fwd, (0.0, 1.0, 0.0), atol=1e-15)


def test_log_and_exp_round_trip():
    # GIVEN unit quaternions on the short-way hemisphere
    for q in _random_quats(50):
        qp = quat.positive(q)
        # WHEN log_v (eq. 44) is followed by exp
        back = quat.exp_v(quat.log_v(qp))
        # THEN the quaternion returns, and |log_v| is half the rotation angle (errata note 4)
        assert _close(back, qp, 1e-14)
        assert 2.0 * math.sqrt(sum(x * x for x in quat.log_v(qp))) == pytest.approx(
            quat.distance(qp), abs=1e-14
        )


def test_full_quaternion_log_and_exp_are_the_vector_forms():
    # GIVEN unit quaternions on the short-way hemisphere
    for q in _random_quats(20):
        qp = quat.positive(q)
        # WHEN log (a pure quaternion) and exp are taken
        lg = quat.log(qp)
        # THEN log q = (0, log_v q), exp inverts it, and exp refuses a non-pure argument
        assert lg[0] == 0.0 and lg[1:] == quat.log_v(qp)
        assert _close(quat.exp(lg), qp, 1e-14)
    with pytest.raises(quat.QuaternionError, match="non-pure"):
        quat.exp((0.5, 0.1, 0.0, 0.0))


def test_log_v_at_identity_is_zero():
    # GIVEN the identity and its antipode
    # WHEN log_v is taken  THEN it is exactly zero for both (paper §II-A: log ±q_id = 0)
    assert quat.log_v(quat.IDENTITY) == (0.0, 0.0, 0.0)
    assert quat.log_v((-1.0, 0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("angle", [1e-8, 1e-12, 3e-7])
def test_log_v_of_tiny_rotations_keeps_full_precision(angle):
    # GIVEN a rotation of a tiny angle about an oblique axis
    axis = (0.36, -0.48, 0.8)
    q = quat.from_axis_angle(axis, angle)
    # WHEN log_v is taken (series 46 below 1e-6)
    v = quat.log_v(q)
    # THEN |log_v| = angle/2 to double precision (an acos-based log would return 0 here)
    norm = math.sqrt(sum(x * x for x in v))
    assert norm == pytest.approx(angle / 2, rel=1e-15)
    assert np.allclose(np.array(v) / norm, axis, atol=1e-15)


def test_log_v_near_pi_keeps_full_precision():
    # GIVEN a rotation by π − 1e-6 about an oblique axis
    angle = math.pi - 1e-6
    axis = (0.36, -0.48, 0.8)
    q = quat.from_axis_angle(axis, angle)
    # WHEN log_v is taken
    v = quat.log_v(q)
    # THEN its norm is (π − 1e-6)/2 to the last few ulps, along the axis
    norm = math.sqrt(sum(x * x for x in v))
    assert abs(norm - angle / 2) < 4e-16
    assert np.allclose(np.array(v) / norm, axis, atol=1e-15)


def test_positive_operator_gives_the_short_way():
    # GIVEN a rotation of 200° (the long way round of 160°)
    q = quat.from_axis_angle((0.0, 0.0, 1.0), math.radians(200.0))
    # WHEN the (·)⁺ operator (eq. 5) is applied
    qp = quat.positive(q)
    # THEN q0 >= 0, the same rotation, and an angle of 160° the other way round
    assert qp[0] >= 0.0
    assert np.allclose(quat.dcm(qp), quat.dcm(q), atol=1e-15)
    assert quat.distance(q) == pytest.approx(math.radians(160.0), abs=1e-14)
    rv = quat.to_rotation_vector(q)
    assert np.allclose(rv, (0.0, 0.0, -math.radians(160.0)), atol=1e-14)


def test_geodesic_distance_properties():
    # GIVEN random pairs
    qs = _random_quats(40)
    for a, b in zip(qs[0::2], qs[1::2]):
        d = quat.angle_between(a, b)
        # THEN (eq. 6): in [0, π], symmetric, invariant to the sign of either quaternion,
        # and equal to the angle of the relative rotation matrix
        assert 0.0 <= d <= math.pi
        assert d == pytest.approx(quat.angle_between(b, a), abs=1e-14)
        assert d == pytest.approx(quat.angle_between(a, tuple(-x for x in b)), abs=1e-14)
        r = np.array(quat.dcm(a)).T @ np.array(quat.dcm(b))
        assert d == pytest.approx(math.acos(np.clip((np.trace(r) - 1) / 2, -1, 1)), abs=1e-7)


def test_euler_round_trip():
    # GIVEN ZYX angles away from the pitch singularity
    rng = np.random.default_rng(3)
    for r, p, y in rng.uniform((-3.1, -1.5, -3.1), (3.1, 1.5, 3.1), (30, 3)):
        # WHEN converted to q and back
        back = quat.to_euler_zyx(quat.from_euler_zyx(r, p, y))
        # THEN the angles return; and q equals q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)
        assert np.allclose(back, (r, p, y), atol=1e-12)
        composed = quat.mul(quat.mul(quat.from_axis_angle((0, 0, 1), y),
                                     quat.from_axis_angle((0, 1, 0), p)),
                            quat.from_axis_angle((1, 0, 0), r))
        assert _close(quat.from_euler_zyx(r, p, y), composed, 1e-14)


def test_integrate_constant_rate_is_exact():
    # GIVEN a constant body rate
    w = (0.7, -1.3, 2.1)
    q0 = quat.from_euler_zyx(0.2, -0.1, 0.5)
    # WHEN integrated for 1000 steps of 1 ms (eq. 7)
    q = q0
    for _ in range(1000):
        q = quat.integrate(q, w, 1e-3)
    # THEN it equals q0 ⊗ exp(ω·1 s / 2), a rotation of |ω| rad about ω
    expect = quat.mul(q0, quat.from_rotation_vector(w))
    assert _close(quat.positive(q), quat.positive(expect), 1e-12)


def test_distance_derivative_is_twice_the_printed_eq8():
    # GIVEN an error quaternion moving with a body rate not parallel to its axis
    q = quat.from_axis_angle((1.0, 0.2, -0.3), 1.1)
    w = (0.9, -0.6, 0.5)
    h = 1e-6
    # WHEN ½ d/dt ‖q‖² is differentiated numerically along q̇ = ½ q ⊗ ω
    qp, qm = quat.integrate(q, w, h), quat.integrate(q, w, -h)
    lhs = 0.5 * (quat.distance(qp) ** 2 - quat.distance(qm) ** 2) / (2 * h)
    lv = quat.log_v(quat.positive(q))
    rhs_printed = sum(a * b for a, b in zip(w, lv))
    # THEN it is 2 ωᵀ log_v q⁺ (errata note 4), not the printed ωᵀ log_v q⁺ of (8)
    assert lhs == pytest.approx(2.0 * rhs_printed, rel=1e-6)
    assert abs(lhs - rhs_printed) > 0.4 * abs(lhs)


def test_hysteretic_switch_ignores_representation_flips():
    # GIVEN an error path slowly passing 180° while its sign flips every sample
    sw = quat.HystereticSwitch(0.2)
    axis = (0.0, 0.6, 0.8)
    out = []
    for k, ang in enumerate(np.linspace(math.radians(150), math.radians(200), 300)):
        q = quat.from_axis_angle(axis, float(ang))
        if k % 2:
            q = tuple(-x for x in q)
        out.append(sw.apply(q))
    # WHEN the switch lifts it  THEN the output is continuous: no jump at q0 = 0 (the
    # memoryless (5) would flip at 180°), it keeps rotating the same way
    steps = [max(abs(a - b) for a, b in zip(p, n)) for p, n in itertools.pairwise(out)]
    assert max(steps) < 0.01
    # and beyond 180° + asin(δ)·2 it finally takes the short way
    q = quat.from_axis_angle(axis, math.radians(230))
    assert sw.apply(q)[0] > 0.0


def test_hysteretic_switch_jumps_only_beyond_delta():
    # GIVEN a path across q0 = 0 with δ = 0.2
    sw = quat.HystereticSwitch(0.2)
    axis = (1.0, 0.0, 0.0)
    seen = []
    for ang in np.linspace(math.radians(170), math.radians(210), 401):
        sw.apply(quat.from_axis_angle(axis, float(ang)))
        seen.append((float(ang), sw.h))
    # WHEN the lifted q0 = cos(angle/2) crosses −δ
    flip = next(a for a, h in seen if h < 0)
    # THEN h flips there, not at 180°
    assert math.cos(flip / 2) == pytest.approx(-0.2, abs=2e-3)


def test_command_in_body_is_the_error_quaternion_and_its_transposed_rotation():
    # GIVEN estimates q, commands q_c and two command-frame vectors
    qs, qcs = _random_quats(20), _random_quats(20, seed=RNG_SEED + 1)
    rng = np.random.default_rng(RNG_SEED + 2)
    for q, qc in zip(qs, qcs):
        a, b = (tuple(float(x) for x in rng.standard_normal(3)) for _ in range(2))
        # WHEN the laws' shared step is taken
        out = quat.command_in_body(q, qc, a, b)
        # THEN it is q_e = q̄_c ⊗ q (14) and R_BC v = ρ(q_e)ᵀ v for both vectors
        qe = quat.mul(quat.conj(qc), q)
        assert _close(out[:4], qe, 1e-15)
        assert _close(out[4:7], quat.rotate_inv(qe, a), 1e-14)
        assert _close(out[7:10], quat.rotate_inv(qe, b), 1e-14)

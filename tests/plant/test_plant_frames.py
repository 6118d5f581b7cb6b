"""plant.model.frames: PyBullet ENU/FLU (x, y, z, w) <-> NED/FRD (w, x, y, z), round trips and the
inertial-frame offset of PyBullet's base."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from plant.model import frames
from plant.model.frames import BodyState, InertialOffset


def _random_quat(rng: np.random.Generator) -> tuple[float, float, float, float]:
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    return tuple(float(x) for x in q)


def _same_rotation(p, q, tol=1e-12) -> bool:
    return abs(abs(float(np.dot(p, q))) - 1.0) < tol


def test_quaternion_round_trip():
    # GIVEN random attitudes WHEN converted to PyBullet and back THEN they are unchanged
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = _random_quat(rng)
        back = frames.q_NB_from_pybullet(frames.pybullet_from_q_NB(q))
        assert np.allclose(back, q, atol=1e-15)


def test_vector_maps_are_their_own_inverse():
    # GIVEN a vector WHEN mapped NED->ENU->NED and FRD->FLU->FRD THEN it is unchanged
    v = (1.0, -2.0, 3.5)
    assert frames.ned_from_enu(frames.enu_from_ned(v)) == v
    assert frames.frd_from_flu(frames.flu_from_frd(v)) == v
    assert frames.enu_from_ned((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)


def test_level_vehicle_facing_north_is_pybullet_yaw_90():
    # GIVEN q_NB = identity (level, nose north) WHEN converted THEN PyBullet's FLU x axis
    # points north = ENU +y, i.e. a yaw of +90° about ENU z
    orn = frames.pybullet_from_q_NB((1.0, 0.0, 0.0, 0.0))
    r = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
    assert np.allclose(r[:, 0], (0, 1, 0), atol=1e-15)  # forward = north
    assert np.allclose(r[:, 2], (0, 0, 1), atol=1e-15)  # FLU up = ENU up


def test_conversion_agrees_with_pybullet_rotation_of_vectors():
    # GIVEN a random attitude and a body vector WHEN rotated our way (FRD->NED) and
    # PyBullet's way (FLU->ENU with PyBullet's matrix) THEN both give the same world vector
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = _random_quat(rng)
        v_B = tuple(float(x) for x in rng.standard_normal(3))
        ours = frames.rotate(q, v_B)
        r_WL = np.array(pb.getMatrixFromQuaternion(frames.pybullet_from_q_NB(q))).reshape(3, 3)
        theirs = frames.ned_from_enu(tuple(r_WL @ np.array(frames.flu_from_frd(v_B))))
        assert np.allclose(ours, theirs, atol=1e-12)


def test_wrench_rotation_to_enu_equals_rotate_then_enu():
    # GIVEN random attitudes and two body vectors (a force and a torque)
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = _random_quat(rng)
        a, b = (tuple(float(x) for x in rng.standard_normal(3)) for _ in range(2))
        # WHEN both are taken to PyBullet's world in one call
        a_W, b_W = frames.enu_rotated(q, a, b)
        # THEN each is exactly enu_from_ned(rotate(q, v)), which PyBullet's matrix confirms
        assert a_W == frames.enu_from_ned(frames.rotate(q, a))
        assert b_W == frames.enu_from_ned(frames.rotate(q, b))
        r_WL = np.array(pb.getMatrixFromQuaternion(frames.pybullet_from_q_NB(q))).reshape(3, 3)
        assert np.allclose(a_W, r_WL @ np.array(frames.flu_from_frd(a)), atol=1e-12)


def test_inverse_rotation_undoes_the_rotation():
    # GIVEN random attitudes and vectors  WHEN rotated and rotated back  THEN unchanged
    rng = np.random.default_rng(4)
    for _ in range(200):
        q = _random_quat(rng)
        v = tuple(float(x) for x in rng.standard_normal(3))
        assert np.allclose(frames.rotate_inv(q, frames.rotate(q, v)), v, atol=1e-14)
        assert frames.rotate_inv(q, v) == frames.rotate(frames.quat_conj(q), v)


def test_dcm_and_rotate_match_paper_eq_1():
    # GIVEN q WHEN R(q) = I + 2 q0 [ε]x + 2 [ε]x² (1) THEN dcm and rotate agree with it
    q = (0.8, 0.2, -0.4, 0.4)
    q = tuple(np.array(q) / np.linalg.norm(q))
    e = np.array(q[1:])
    ex = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    r = np.eye(3) + 2 * q[0] * ex + 2 * ex @ ex
    assert np.allclose(frames.dcm(q), r, atol=1e-15)
    assert np.allclose(frames.rotate(q, (1.0, 2.0, 3.0)), r @ (1, 2, 3), atol=1e-14)
    assert np.allclose(frames.rotate_inv(q, (1.0, 2.0, 3.0)), r.T @ (1, 2, 3), atol=1e-14)
    assert _same_rotation(frames.quat_from_dcm(frames.dcm(q)), q)


def test_euler_zyx_yaw_is_about_down():
    # GIVEN yaw 90° WHEN the body x axis is rotated into NED THEN it points east
    q = frames.quat_from_euler_zyx(0.0, 0.0, math.pi / 2)
    assert np.allclose(frames.rotate(q, (1.0, 0.0, 0.0)), (0, 1, 0), atol=1e-15)
    q = frames.quat_from_euler_zyx(math.radians(10), 0.0, 0.0)  # roll right: right wing down
    assert frames.rotate(q, (0.0, 1.0, 0.0))[2] > 0


@pytest.mark.parametrize("with_offset", [False, True])
def test_body_state_round_trip_through_the_inertial_frame(with_offset):
    # GIVEN a body-origin state and an inertial frame offset (CoM and principal axes) WHEN
    # converted to PyBullet's base state and back THEN the state is unchanged
    rng = np.random.default_rng(3)
    offset = (
        InertialOffset((0.011, 0.011, -0.002), _random_quat(rng)) if with_offset
        else frames.NO_OFFSET
    )
    state = BodyState((1.0, -2.0, -3.0), _random_quat(rng), (0.5, 0.2, -0.1), (1.0, -2.0, 0.5))
    back = frames.body_state_from_pybullet(*frames.pybullet_from_body_state(state, offset), offset)
    assert np.allclose(back.p_N_m, state.p_N_m, atol=1e-14)
    assert _same_rotation(back.q_NB, state.q_NB)
    assert np.allclose(back.v_N_m_s, state.v_N_m_s, atol=1e-14)
    assert np.allclose(back.omega_B_rad_s, state.omega_B_rad_s, atol=1e-14)


def test_inertia_to_flu_flips_the_xy_and_xz_products():
    # GIVEN a tensor in FRD WHEN expressed in FLU (C J C, C = diag(1,-1,-1)) THEN it matches
    j = ((1.0, 0.1, 0.2), (0.1, 2.0, 0.3), (0.2, 0.3, 3.0))
    c = np.diag([1.0, -1.0, -1.0])
    assert np.allclose(frames.inertia_flu_from_frd(j), c @ np.array(j) @ c)

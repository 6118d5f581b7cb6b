"""The C law's quaternion math (firmware/law/quat.c) against the analytic cases of
tests/controller/test_ctl_quat.py, with float32 tolerances: inputs are rounded to float32
first, and the C result is compared with the double-precision value *of those inputs*, so a
tolerance of a few float32 ulps (ε = 1.19e-7 relative) is the whole budget."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from fw_law import F3, F4, QuatSwitch, fa

from controller.law import quat
from controller.law.quat import HystereticSwitch

EPS32 = float(np.finfo(np.float32).eps)


def _f32(v) -> tuple[float, ...]:
    return tuple(float(np.float32(x)) for x in v)


def _log_c(lib, q) -> np.ndarray:
    out = F3()
    lib.quat_log_v(fa(q), out)
    return np.array(out[:])


def test_log_v_at_identity_is_zero(law_lib):
    # GIVEN the identity and its antipode  WHEN the C log_v is taken  THEN exactly zero
    assert list(_log_c(law_lib, (1.0, 0.0, 0.0, 0.0))) == [0.0, 0.0, 0.0]
    assert list(_log_c(law_lib, (-1.0, 0.0, 0.0, 0.0))) == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("angle", [1e-8, 1e-6, 3e-7, 1e-4, 0.3])
def test_log_v_of_small_rotations_keeps_float_precision(law_lib, angle):
    # GIVEN a small rotation about an oblique axis, rounded to float32
    q = _f32(quat.from_axis_angle((0.36, -0.48, 0.8), angle))
    # WHEN the C log_v is taken (series (46) below |ε| = 1e-6)
    v = _log_c(law_lib, q)
    # THEN it is the double log_v of the same float32 quaternion to 2 ulps (an acos-based log
    # would lose everything here)
    ref = np.array(quat.log_v(q))
    assert np.linalg.norm(v - ref) <= 2 * EPS32 * np.linalg.norm(ref)


def test_log_v_near_pi_keeps_float_precision(law_lib):
    # GIVEN a rotation by π − 1e-3 (q0 ≈ 5e-4) about an oblique axis, in float32
    q = _f32(quat.from_axis_angle((0.36, -0.48, 0.8), math.pi - 1e-3))
    # WHEN log_v is taken  THEN atan2 keeps its norm ≈ π/2 to 2 ulps of π/2
    v = _log_c(law_lib, q)
    ref = np.array(quat.log_v(q))
    assert np.linalg.norm(v - ref) <= 2 * EPS32 * math.pi / 2
    assert abs(np.linalg.norm(v) - (math.pi - 1e-3) / 2) < 1e-6


def test_command_in_body_is_the_error_quaternion_and_its_rotation(law_lib):
    # GIVEN random unit q, q_c and command vectors a, b (float32)
    rng = np.random.default_rng(11)
    for _ in range(200):
        q = _f32(quat.normalize(tuple(rng.normal(size=4))))
        qc = _f32(quat.normalize(tuple(rng.normal(size=4))))
        a, b = _f32(rng.normal(size=3)), _f32(rng.normal(size=3))
        res = (ctypes.c_float * 10)()
        law_lib.quat_command_in_body(fa(q), fa(qc), fa(a), fa(b), res)
        # THEN it equals q̄_c ⊗ q and R_BC v = rotate_inv(q_e, v) of the Python law
        ref = quat.command_in_body(q, qc, a, b)
        assert np.allclose(res[:], ref, rtol=0, atol=8 * EPS32 * (1 + max(map(abs, a + b))))


def test_hysteretic_switch_follows_the_python_switch(law_lib):
    # GIVEN a slow rotation through 360° about x with the sign of q flipped at random
    rng = np.random.default_rng(3)
    sw_c = QuatSwitch()
    assert law_lib.quat_switch_init(sw_c, 1, 0.2)
    sw_py = HystereticSwitch(0.2)
    for k in range(720):
        q = quat.from_axis_angle((1.0, 0.0, 0.0), math.radians(k * 0.5))
        if rng.random() < 0.5:
            q = tuple(-x for x in q)
        q = _f32(q)
        out = F4()
        law_lib.quat_switch_apply(sw_c, fa(q), out)
        # THEN the C switch picks the same representative, tick by tick (jumps beyond δ only)
        assert np.allclose(out[:], sw_py.apply(q), atol=0.0)
        assert sw_c.h == sw_py.h

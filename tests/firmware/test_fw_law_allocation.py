"""The C law's prioritized allocation (firmware/law/allocation.c) against the cases of
tests/controller/test_ctl_allocation.py and, wrench by wrench, against the Python allocator."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from fw_law import AllocResult, AllocState, Geometry

from controller.core.c_records import GEOMETRY, design_record
from controller.law.allocation import SAT_ROLL_PITCH, SAT_YAW, Allocator
from controller.law.params import DesignParams, rotor_geometry


@pytest.fixture(scope="module", params=["paper", "px4_quad_x"])
def alloc(request, law_lib):
    design = DesignParams()
    g = Geometry()
    assert law_lib.design_geometry(GEOMETRY[request.param], design.arm_length_m, g)
    a = AllocState()
    assert law_lib.alloc_from_design(a, design_record(design), g)
    py = Allocator.from_design(design, rotor_geometry(request.param, design.arm_length_m))
    return law_lib, a, py


def _allocate(lib, a, tx, ty, tz, f) -> AllocResult:
    r = AllocResult()
    lib.alloc_allocate(a, tx, ty, tz, f, r)
    return r


def test_allocation_inverts_the_mixer_inside_the_limits(alloc):
    lib, a, _ = alloc
    # GIVEN a wrench every rotor can meet  WHEN allocated  THEN M f (13) gives it back
    r = _allocate(lib, a, 0.05, -0.04, 0.01, 8.0)
    assert r.saturation == 0
    w = (ctypes.c_float * 4)()
    lib.alloc_wrench(a, r.thrust_N, w)
    assert np.allclose(w[:], (0.05, -0.04, 0.01, 8.0), atol=2e-6)


def test_saturated_roll_pitch_keeps_its_direction_and_the_limits(alloc):
    lib, a, py = alloc
    # GIVEN far too much roll and pitch  WHEN allocated
    r = _allocate(lib, a, 3.0, -1.5, 0.0, 8.0)
    # THEN roll/pitch is scaled with its direction kept, no rotor leaves [f_min, f_max]
    assert r.saturation & SAT_ROLL_PITCH
    assert r.tau_N_m[0] / r.tau_N_m[1] == pytest.approx(-2.0, rel=1e-6)
    assert all(
        py.fmin[i] * (1 - 1e-6) <= r.thrust_N[i] <= py.fmax[i] * (1 + 1e-6) for i in range(4)
    )


def test_yaw_is_given_up_first(alloc):
    lib, a, _ = alloc
    # GIVEN roll within reach and a yaw demand beyond what is left
    r = _allocate(lib, a, 0.3, 0.0, 0.5, 8.0)
    # THEN roll and thrust are met in full, only yaw is reduced
    assert r.saturation == SAT_YAW
    assert r.tau_N_m[0] == pytest.approx(0.3, rel=1e-6)
    assert r.thrust_total_N == pytest.approx(8.0, rel=1e-6)
    assert 0.0 <= r.tau_N_m[2] < 0.5


def test_every_wrench_is_allocated_as_the_python_law_does(alloc):
    # GIVEN random wrenches, many of them saturating
    lib, a, py = alloc
    rng = np.random.default_rng(4)
    n = 1000
    taus = rng.normal(scale=(0.6, 0.6, 0.2), size=(n, 3)).astype(np.float32).tolist()
    fs = rng.uniform(0.0, 18.0, size=n).astype(np.float32).tolist()
    c_rows, py_rows, same_bits = [], [], 0
    for (tx, ty, tz), f in zip(taus, fs):
        r = _allocate(lib, a, tx, ty, tz, f)
        ref = py.allocate(tx, ty, tz, f)
        c_rows.append((*r.thrust_N, *r.tau_N_m))
        py_rows.append((*ref.thrust_N, *ref.tau_N_m))
        same_bits += r.saturation == ref.saturation
    # THEN thrusts and torques agree to float32 precision of the largest thrust (4 N)
    assert np.abs(np.array(c_rows) - np.array(py_rows)).max() < 1e-5
    # and the priorities decided alike (a flag may differ only on a threshold, in float)
    assert same_bits >= n - 2

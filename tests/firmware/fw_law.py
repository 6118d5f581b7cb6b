"""ctypes mirrors of the C law's module records and prototypes of its module functions, for
the per-module tests (the flight core's records are in ``controller.core.c_law``)."""

from __future__ import annotations

import ctypes as C

from controller.core.c_records import F3, F4, Design

F = C.c_float
P = C.POINTER


class QuatSwitch(C.Structure):
    _fields_ = [("enabled", C.c_int), ("delta", F), ("h", F), ("has_last", C.c_int), ("last", F4)]


class BlState(C.Structure):
    _fields_ = [
        ("j", F3),
        ("k_q", F),
        ("k_w", F),
        ("sw", QuatSwitch),
        ("log_e", F3),
        ("omega_bc", F3),
        ("nu", F3),
    ]


class MracGainsC(C.Structure):
    _fields_ = [
        (n, F)
        for n in (
            "k_e",
            "gamma_theta",
            "gamma_ell",
            "gamma_tau",
            "sigma_theta",
            "sigma_ell",
            "sigma_tau",
            "k_f",
            "theta_max",
            "ell_min",
            "ell_max",
            "tau_d_max",
            "eps",
        )
    ]


class BoxTerms(C.Structure):
    _fields_ = [("c", F), ("one_eps", F), ("r2", F), ("eps_r2", F)]


class MracState(C.Structure):
    _fields_ = [
        ("g", MracGainsC),
        ("dt", F),
        ("j_d", F3),
        ("lambda_d", F3),
        ("theta_D", F3),
        ("theta_d", F3),
        ("box_theta", BoxTerms),
        ("box_ell", BoxTerms),
        ("box_tau", BoxTerms),
        ("theta_hat", F3),
        ("ell", F3),
        ("tau_d_hat", F3),
        ("omega_m", F3),
        ("e", F3),
        ("phi", F3),
        ("tau_star_prev_valid", C.c_int),
        ("tau_star_prev", F3),
    ]


class Geometry(C.Structure):
    _fields_ = [("profile", C.c_int), ("x_m", F4), ("y_m", F4), ("yaw_sign", F4)]


class AllocState(C.Structure):
    _fields_ = [
        ("M", F4 * 4),
        ("mx", F4),
        ("my", F4),
        ("mz", F4),
        ("mf", F4),
        ("fmin", F4),
        ("fmax", F4),
        ("lo", F4),
        ("hi", F4),
        ("span", F),
    ]


class AllocResult(C.Structure):
    _fields_ = [("thrust_N", F4), ("tau_N_m", F3), ("thrust_total_N", F), ("saturation", C.c_int)]


def declare(lib: C.CDLL) -> C.CDLL:
    """Set the prototypes of the module functions the tests call."""
    protos = {
        "quat_log_v": (None, P(F), P(F)),
        "quat_command_in_body": (None, P(F), P(F), P(F), P(F), P(F)),
        "quat_switch_init": (C.c_int, P(QuatSwitch), C.c_int, F),
        "quat_switch_apply": (None, P(QuatSwitch), P(F), P(F)),
        "bl_init": (C.c_int, P(BlState), P(F), F, F, P(QuatSwitch)),
        "bl_torque": (None, P(BlState), P(F), P(F), P(F), P(F), P(F), P(F)),
        "mrac_smelt_petal": (F, P(F)),
        "mrac_smelt_petal_normal": (None, P(F), P(F)),
        "design_theta_of_inertia": (None, P(F), P(F)),
        "mrac_init": (C.c_int, P(MracState), P(F), P(MracGainsC), F),
        "mrac_observe": (None, P(MracState), P(F)),
        "mrac_control": (None, P(MracState), P(F), P(F)),
        "mrac_predict": (None, P(MracState), P(F)),
        "mrac_idle": (None, P(MracState), P(F), P(F)),
        "proj_scalar": (F, F, F, F, F, F),
        "proj_euler_box": (F, F, F, F, F, F, F),
        "proj_ball": (None, C.c_int, P(F), P(F), P(F), F, F, P(F)),
        "design_geometry": (C.c_int, C.c_int, F, P(Geometry)),
        "alloc_from_design": (C.c_int, P(AllocState), P(Design), P(Geometry)),
        "alloc_allocate": (None, P(AllocState), F, F, F, F, P(AllocResult)),
        "alloc_wrench": (None, P(AllocState), P(F), P(F)),
    }
    for name, (res, *args) in protos.items():
        fn = getattr(lib, name)
        fn.restype = res
        fn.argtypes = args
    return lib


def fa(values) -> C.Array:
    """A C float array of ``values``."""
    return (F * len(values))(*values)

"""Pieces shared by the peer control laws (``px4``, ``lee``): the vehicle's torque
authority and the checks of their gains.

All three laws (the paper's (24), PX4's cascade, Lee's SO(3) law) take the same generator
command (q_c, ᶜω_c, ᶜω̇_c) of (20) and return τ_b [N m, body FRD]; they differ only in how
they turn the error into torque. Plain floats throughout (the 1 kHz budget,
docs/contributing.md).
"""

from __future__ import annotations

import math

from controller.law.params import DesignParams, RotorGeometry
from controller.law.quat import Vec3


def torque_authority(design: DesignParams, geometry: RotorGeometry) -> Vec3:
    """Largest torque per body axis [N m] at mid thrust: half the rotors at T_max, half idle.

    τ_x,max = T_max Σ|y_i| / 2, τ_y,max = T_max Σ|x_i| / 2, τ_z,max = c_m T_max Σ|s_i| / 2,
    with T_max = c_f,D ω_max² and the rotor offsets x_i, y_i and spin signs s_i of the
    geometry. For the X frame with l = arm / √2: (2 T_max l, 2 T_max l, 2 c_m T_max); for the
    reference vehicle (0.968, 0.968, 0.191) N m (notes/control_plant.md §1.2). The idle
    thrust (c_f ω_min², 1.4 % of T_max here) is neglected, as in that estimate.
    """
    t_max = design.thrust_max_N
    return (
        t_max * sum(abs(y) for y in geometry.y_m) / 2.0,
        t_max * sum(abs(x) for x in geometry.x_m) / 2.0,
        design.moment_coefficient_m * t_max * sum(abs(s) for s in geometry.yaw_sign) / 2.0,
    )


def check_finite(name: str, values: tuple[float, ...] | list[float]) -> None:
    """Raise ValueError naming ``name`` when a gain or limit is not a finite number."""
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ValueError(f"{name} = {values!r}: every value must be a finite number")

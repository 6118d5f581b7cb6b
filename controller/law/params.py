"""The controller's design model: J_D, c_f,D, c_m,D, T_M,D, ESC map, rotor limits, mass_D.

This is the controller's OWN copy of the vehicle (DESIGN §3): it is never imported from the
plant, so that "roughly estimated" design parameters (the point of the paper, §IV-B) are a
mission's ``[design]`` table, not a code change. Defaults are the reference vehicle of
DESIGN §5.

Rotor geometry profiles (DESIGN §2): the paper's matrix M (13) defines motor 1..4 and the yaw
sign, so its motors are 1 rear-right, 2 front-right, 3 rear-left, 4 front-left; PX4's quad-X
order is 1 front-right, 2 rear-left, 3 front-left, 4 rear-right (front-right and rear-left
spin CCW seen from above, whose reaction moment is +z in FRD). ``l`` is the x/y offset of a
rotor, arm length / √2 for an X frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

GEOMETRIES = ("paper", "px4_quad_x")


class DesignError(ValueError):
    """A design parameter outside its allowed range; the message names key, value, range."""


class RotorGeometry(NamedTuple):
    """Rotor layout of a profile, in the profile's motor order.

    x_m, y_m : rotor positions in body FRD [m] (thrust along −b_z, so τ_x = −y f, τ_y = x f).
    yaw_sign : +1 where the rotor's reaction moment is +c_m f about b_z, −1 otherwise.
    """

    name: str
    x_m: tuple[float, float, float, float]
    y_m: tuple[float, float, float, float]
    yaw_sign: tuple[float, float, float, float]


def rotor_geometry(profile: str, arm_length_m: float) -> RotorGeometry:
    """The rotor layout of ``profile`` ('paper' or 'px4_quad_x') for an X frame."""
    l = arm_length_m / math.sqrt(2.0)
    if profile == "paper":
        # motors 1 RR, 2 FR, 3 RL, 4 FL; the rows of M (13): τx (−l,−l,l,l), τy (−l,l,−l,l),
        # τz c_m (1,−1,−1,1)
        return RotorGeometry("paper", (-l, l, -l, l), (l, l, -l, -l), (1.0, -1.0, -1.0, 1.0))
    if profile == "px4_quad_x":
        # motors 1 FR (CCW), 2 RL (CCW), 3 FL (CW), 4 RR (CW)
        return RotorGeometry(
            "px4_quad_x", (l, -l, l, -l), (l, -l, -l, l), (1.0, 1.0, -1.0, -1.0)
        )
    raise DesignError(f"geometry {profile!r}: allowed {', '.join(map(repr, GEOMETRIES))}")


# key: (low, high, low_open) for scalar fields; vectors check each component
_RANGES: dict[str, tuple[float, float, bool]] = {
    "mass_kg": (0.05, 20.0, False),
    "inertia_kg_m2": (1e-5, 1.0, False),
    "thrust_coefficient_N_s2": (1e-8, 1e-3, False),
    "moment_coefficient_m": (1e-4, 0.5, False),
    "motor_time_constant_s": (0.0, 1.0, False),
    "esc_gain_rad_s": (1.0, 20000.0, False),
    "esc_offset_rad_s": (0.0, 5000.0, False),
    "rotor_speed_min_rad_s": (0.0, 20000.0, False),
    "rotor_speed_max_rad_s": (1.0, 20000.0, False),
    "arm_length_m": (0.01, 2.0, False),
    "gravity_m_s2": (9.0, 10.5, False),
}


@dataclass(frozen=True)
class DesignParams:
    """The controller's nominal vehicle model (units in the names).

    mass_kg : m_D, for the height hold's weight feed-forward.
    inertia_kg_m2 : diag(J_D) in body FRD (principal axes, paper §III-D2).
    thrust_coefficient_N_s2 : c_f,D, f_i = c_f ω_i² [N/(rad/s)²].
    moment_coefficient_m : c_m,D, reaction moment τ_i = c_m f_i [m].
    motor_time_constant_s : T_M,D of the rotor-speed lag (11).
    esc_gain_rad_s, esc_offset_rad_s : ESC map ω_tar = c_u1 u + c_u0, u in [0, 1] (§II-B).
    rotor_speed_min_rad_s, rotor_speed_max_rad_s : the allocation's per-rotor speed limits
        (§III-C: a lower limit so that no motor halts in flight); inside the ESC range.
    arm_length_m : rotor distance from the centre; l = arm / √2 for the X frame.
    gravity_m_s2 : g.
    """

    mass_kg: float = 0.80
    inertia_kg_m2: tuple[float, float, float] = (6.5e-3, 6.5e-3, 1.2e-2)
    thrust_coefficient_N_s2: float = 5.57e-6
    moment_coefficient_m: float = 0.0244
    motor_time_constant_s: float = 0.05
    esc_gain_rad_s: float = 738.0
    esc_offset_rad_s: float = 100.0
    rotor_speed_min_rad_s: float = 100.0
    rotor_speed_max_rad_s: float = 838.0
    arm_length_m: float = 0.175
    gravity_m_s2: float = 9.80665

    def __post_init__(self) -> None:
        _check_all(self, source="DesignParams")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], *, source: str = "[design]") -> DesignParams:
        """Defaults overridden by ``mapping`` (a mission's ``[design]`` table).

        Raises DesignError naming ``source``, the key, the value and the allowed range.
        """
        names = [f.name for f in fields(cls)]
        values: dict[str, Any] = {}
        for key, value in mapping.items():
            if key not in names:
                raise DesignError(
                    f"{source}: {key} = {value!r}: unknown key; allowed: {', '.join(names)}"
                )
            if key == "inertia_kg_m2":
                if (not isinstance(value, list | tuple) or len(value) != 3
                        or any(isinstance(v, bool) or not isinstance(v, int | float)
                               for v in value)):
                    raise DesignError(
                        f"{source}: {key} = {value!r}: must be 3 numbers [Jx, Jy, Jz] (kg m², "
                        "principal axes)"
                    )
                values[key] = tuple(float(v) for v in value)
            else:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise DesignError(f"{source}: {key} = {value!r}: must be a number")
                values[key] = float(value)
        params = cls.__new__(cls)
        for f in fields(cls):
            object.__setattr__(params, f.name, values.get(f.name, f.default))
        _check_all(params, source=source)
        return params

    # -- derived quantities --------------------------------------------------------------
    @property
    def lambda_D(self) -> tuple[float, float, float]:
        """Design control effectiveness Λ_D = J_D⁻¹ [1/(kg m²)] (paper §III-D2)."""
        jx, jy, jz = self.inertia_kg_m2
        return (1.0 / jx, 1.0 / jy, 1.0 / jz)

    @property
    def theta_D(self) -> tuple[float, float, float]:
        """Design gyroscopic parameters Θ_D of (27): ((Jz−Jy)/Jx, (Jx−Jz)/Jy, (Jy−Jx)/Jz)."""
        return theta_of_inertia(self.inertia_kg_m2)

    @property
    def thrust_min_N(self) -> float:
        """Per-rotor thrust at the minimum speed, c_f ω_min² [N]."""
        return self.thrust_coefficient_N_s2 * self.rotor_speed_min_rad_s ** 2

    @property
    def thrust_max_N(self) -> float:
        """Per-rotor thrust at the maximum speed, c_f ω_max² [N]."""
        return self.thrust_coefficient_N_s2 * self.rotor_speed_max_rad_s ** 2

    @property
    def weight_N(self) -> float:
        return self.mass_kg * self.gravity_m_s2


def theta_of_inertia(j: tuple[float, float, float]) -> tuple[float, float, float]:
    """Θ of (27) for a diagonal inertia (Jx, Jy, Jz)."""
    jx, jy, jz = j
    return ((jz - jy) / jx, (jx - jz) / jy, (jy - jx) / jz)


def _check_all(p: DesignParams, *, source: str) -> None:
    for f in fields(p):
        value = getattr(p, f.name)
        lo, hi, _ = _RANGES[f.name]
        items = value if isinstance(value, tuple) else (value,)
        for v in items:
            if not isinstance(v, int | float) or math.isnan(v) or not lo <= v <= hi:
                raise DesignError(
                    f"{source}: {f.name} = {_show(value)}: allowed range [{lo:g}, {hi:g}]"
                )
    if p.motor_time_constant_s != 0.0 and p.motor_time_constant_s < 1e-3:
        raise DesignError(
            f"{source}: motor_time_constant_s = {p.motor_time_constant_s!r}: 0 (no lag) or "
            "in [0.001, 1] s"
        )
    jx, jy, jz = p.inertia_kg_m2
    if jx + jy < jz or jy + jz < jx or jz + jx < jy:
        raise DesignError(
            f"{source}: inertia_kg_m2 = {_show(p.inertia_kg_m2)}: the principal moments of a "
            "rigid body obey the triangle inequality (Jx + Jy >= Jz and cyclic)"
        )
    esc_lo = p.esc_offset_rad_s
    esc_hi = p.esc_offset_rad_s + p.esc_gain_rad_s
    if not esc_lo <= p.rotor_speed_min_rad_s < p.rotor_speed_max_rad_s <= esc_hi:
        raise DesignError(
            f"{source}: rotor_speed_min_rad_s = {p.rotor_speed_min_rad_s!r}, "
            f"rotor_speed_max_rad_s = {p.rotor_speed_max_rad_s!r}: need "
            f"{esc_lo:g} <= min < max <= {esc_hi:g} rad/s (the ESC range c_u0 .. c_u0 + c_u1)"
        )
    if 4.0 * p.thrust_max_N <= p.weight_N:
        raise DesignError(
            f"{source}: 4 c_f ω_max² = {4.0 * p.thrust_max_N:.3f} N does not lift the weight "
            f"m g = {p.weight_N:.3f} N (check thrust_coefficient_N_s2, rotor_speed_max_rad_s, "
            "mass_kg)"
        )


def _show(v: Any) -> str:
    return repr(list(v)) if isinstance(v, tuple) else repr(v)

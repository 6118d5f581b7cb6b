"""Control allocation (13) with prioritized saturation (22), in thrust space.

M (13) maps the rotor thrusts f to the wrench (τx, τy, τz, F_z) in body FRD, with F_z the
total thrust along −b_z. Its inverse gives rotor thrusts from a desired wrench. Saturation is
prioritized as in paper §III-C (after Wang, Raffler, Holzapfel [26]; the sequence follows
PX4's ControlAllocationSequentialDesaturation and notes/control_plant.md §2.3):

1. roll/pitch: the roll/pitch part of f is scaled down (direction kept) until some
   collective thrust fits every rotor inside [f_min,i, f_max,i];
2. thrust: the collective is clipped to what the roll/pitch part leaves;
3. yaw: the yaw part is scaled by the largest k in [0, 1] that keeps every rotor inside.

Per-rotor limits come from the rotor speed limits (f = c_f ω²), so no rotor is ever
commanded below its minimum speed (no motor halts in flight) or above its maximum. The result
is the saturated command (τ̄_c, F̄_z) of (22), which is also the wrench of the returned rotor
thrusts (the achieved command before motor dynamics).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controller.law.params import DesignParams, RotorGeometry
from hil_bridge.records import record_factory

SAT_ROLL_PITCH = 1  # roll/pitch torque scaled down
SAT_THRUST = 2  # collective thrust clipped
SAT_YAW = 4  # yaw torque reduced

Vec4 = tuple[float, float, float, float]


class AllocationResult(NamedTuple):
    """One allocation.

    thrust_N : per-rotor thrust commands f_i [N], profile order, each in [f_min,i, f_max,i].
    tau_N_m : saturated torque τ̄_c (body FRD) [N m] of (22).
    thrust_total_N : saturated collective F̄_z [N].
    saturation : bit mask of SAT_ROLL_PITCH | SAT_THRUST | SAT_YAW.
    """

    thrust_N: Vec4
    tau_N_m: tuple[float, float, float]
    thrust_total_N: float
    saturation: int


_new_allocation = record_factory(AllocationResult)  # every tick


def mixer_matrix(geometry: RotorGeometry, moment_coefficient_m: float) -> np.ndarray:
    """M of (13): rows τx, τy, τz, F_z; columns the rotors in profile order."""
    return np.array(
        [
            [-y for y in geometry.y_m],
            list(geometry.x_m),
            [moment_coefficient_m * s for s in geometry.yaw_sign],
            [1.0, 1.0, 1.0, 1.0],
        ]
    )


class Allocator:
    """Prioritized allocation for one vehicle (built once; ``allocate`` is the 1 kHz call).

    geometry : rotor layout; moment_coefficient_m : c_m,D.
    thrust_min_N, thrust_max_N : per-rotor limits (4 values each, or one for all).
    """

    def __init__(
        self,
        geometry: RotorGeometry,
        moment_coefficient_m: float,
        thrust_min_N: float | Vec4,
        thrust_max_N: float | Vec4,
    ) -> None:
        fmin = _four(thrust_min_N, "thrust_min_N")
        fmax = _four(thrust_max_N, "thrust_max_N")
        for i in range(4):
            if not 0.0 <= fmin[i] < fmax[i]:
                raise ValueError(
                    f"rotor {i + 1}: thrust limits [{fmin[i]}, {fmax[i]}] N need 0 <= min < max"
                )
        m = mixer_matrix(geometry, moment_coefficient_m)
        if abs(np.linalg.det(m)) < 1e-12:
            raise ValueError(f"mixer matrix of geometry {geometry.name!r} is singular")
        minv = np.linalg.inv(m)
        self.geometry = geometry
        self.M = tuple(tuple(float(v) for v in row) for row in m)
        # columns of M⁻¹: the rotor thrusts of a unit τx, τy, τz and F
        self._mx = tuple(float(v) for v in minv[:, 0])
        self._my = tuple(float(v) for v in minv[:, 1])
        self._mz = tuple(float(v) for v in minv[:, 2])
        self._mf = tuple(float(v) for v in minv[:, 3])
        if min(self._mf) <= 0.0:
            raise ValueError(f"geometry {geometry.name!r}: thrust must raise every rotor")
        self.fmin = fmin
        self.fmax = fmax
        # collective bounds per rotor in units of F: lo_i = f_min,i / m_F,i
        self._lo = tuple(fmin[i] / self._mf[i] for i in range(4))
        self._hi = tuple(fmax[i] / self._mf[i] for i in range(4))
        # the smallest hi_j − lo_i (as step 1 computes it): while the spread of the roll/pitch
        # parts a_i is below it, no pair needs scaling (see allocate)
        self._span = min(h - lo for h in self._hi for lo in self._lo)

    @classmethod
    def from_design(cls, design: DesignParams, geometry: RotorGeometry) -> Allocator:
        return cls(geometry, design.moment_coefficient_m, design.thrust_min_N,
                   design.thrust_max_N)

    def wrench(self, f: Vec4) -> Vec4:
        """(τx, τy, τz, F_z) = M f (13)."""
        m = self.M
        f1, f2, f3, f4 = f
        return (
            m[0][0] * f1 + m[0][1] * f2 + m[0][2] * f3 + m[0][3] * f4,
            m[1][0] * f1 + m[1][1] * f2 + m[1][2] * f3 + m[1][3] * f4,
            m[2][0] * f1 + m[2][1] * f2 + m[2][2] * f3 + m[2][3] * f4,
            f1 + f2 + f3 + f4,
        )

    def unsaturated(self, tau_x: float, tau_y: float, tau_z: float, thrust: float) -> Vec4:
        """f = M⁻¹ (τ, F) without limits (for tests and diagnostics)."""
        mx, my, mz, mf = self._mx, self._my, self._mz, self._mf
        return tuple(  # type: ignore[return-value]
            mx[i] * tau_x + my[i] * tau_y + mz[i] * tau_z + mf[i] * thrust for i in range(4)
        )

    def allocate(self, tau_x: float, tau_y: float, tau_z: float, thrust: float
                 ) -> AllocationResult:
        """Rotor thrusts for the wrench (τx, τy, τz) [N m], F_z [N], with priorities (22).

        The four rotors are written out (this runs every tick). Step 1 looks for the
        largest k <= 1 with k (a_j − a_i) <= hi_j − lo_i for every pair; when the spread
        max a − min a is below the smallest hi_j − lo_i, every such quotient is at least 1
        in floating point too, so the search is skipped with the same result (k = 1).
        """
        mx, my, mz, mf = self._mx, self._my, self._mz, self._mf
        lo, hi = self._lo, self._hi
        sat = 0
        # 1. roll/pitch part, in units of F per rotor: a_i = u_i / m_F,i
        u0 = mx[0] * tau_x + my[0] * tau_y
        u1 = mx[1] * tau_x + my[1] * tau_y
        u2 = mx[2] * tau_x + my[2] * tau_y
        u3 = mx[3] * tau_x + my[3] * tau_y
        a0, a1, a2, a3 = u0 / mf[0], u1 / mf[1], u2 / mf[2], u3 / mf[3]
        if not max(a0, a1, a2, a3) - min(a0, a1, a2, a3) < self._span:  # (or NaN)
            # feasible iff max_i(lo_i − k a_i) <= min_j(hi_j − k a_j):
            # k (a_j − a_i) <= hi_j − lo_i for every pair with a_j > a_i
            a = (a0, a1, a2, a3)
            k = 1.0
            for i in range(4):
                ai = a[i]
                loi = lo[i]
                for j in range(4):
                    d = a[j] - ai
                    if d > 0.0:
                        kk = (hi[j] - loi) / d
                        if kk < k:
                            k = kk
            if k < 1.0:
                sat |= SAT_ROLL_PITCH
                if k < 0.0:
                    k = 0.0
                u0, u1, u2, u3 = k * u0, k * u1, k * u2, k * u3
                a0, a1, a2, a3 = k * a0, k * a1, k * a2, k * a3
                tau_x *= k
                tau_y *= k
        # 2. collective thrust inside what roll/pitch leaves
        f_lo = max(lo[0] - a0, lo[1] - a1, lo[2] - a2, lo[3] - a3)
        f_hi = min(hi[0] - a0, hi[1] - a1, hi[2] - a2, hi[3] - a3)
        if thrust < f_lo:
            thrust = f_lo
            sat |= SAT_THRUST
        elif thrust > f_hi:
            thrust = f_hi
            sat |= SAT_THRUST
        b0 = mf[0] * thrust + u0
        b1 = mf[1] * thrust + u1
        b2 = mf[2] * thrust + u2
        b3 = mf[3] * thrust + u3
        # 3. yaw with what is left: the largest ky <= 1 keeping every rotor inside
        fmin, fmax = self.fmin, self.fmax
        if tau_z != 0.0:
            # per rotor the k that brings it onto its limit (1 when the yaw part is zero)
            ky = 1.0
            w = mz[0] * tau_z
            kk = (fmax[0] - b0) / w if w > 0.0 else (fmin[0] - b0) / w if w < 0.0 else 1.0
            if kk < ky:
                ky = kk
            w = mz[1] * tau_z
            kk = (fmax[1] - b1) / w if w > 0.0 else (fmin[1] - b1) / w if w < 0.0 else 1.0
            if kk < ky:
                ky = kk
            w = mz[2] * tau_z
            kk = (fmax[2] - b2) / w if w > 0.0 else (fmin[2] - b2) / w if w < 0.0 else 1.0
            if kk < ky:
                ky = kk
            w = mz[3] * tau_z
            kk = (fmax[3] - b3) / w if w > 0.0 else (fmin[3] - b3) / w if w < 0.0 else 1.0
            if kk < ky:
                ky = kk
            if ky < 1.0:
                sat |= SAT_YAW
                if ky < 0.0:
                    ky = 0.0
                tau_z *= ky
        # round-off only: the steps above keep every rotor inside its limits
        f0 = b0 + mz[0] * tau_z
        f0 = fmin[0] if f0 < fmin[0] else fmax[0] if f0 > fmax[0] else f0
        f1 = b1 + mz[1] * tau_z
        f1 = fmin[1] if f1 < fmin[1] else fmax[1] if f1 > fmax[1] else f1
        f2 = b2 + mz[2] * tau_z
        f2 = fmin[2] if f2 < fmin[2] else fmax[2] if f2 > fmax[2] else f2
        f3 = b3 + mz[3] * tau_z
        f3 = fmin[3] if f3 < fmin[3] else fmax[3] if f3 > fmax[3] else f3
        return _new_allocation(((f0, f1, f2, f3), (tau_x, tau_y, tau_z), thrust, sat))


class EscMap:
    """Rotor thrust -> ESC command: ω_tar = √(f / c_f,D), u = (ω_tar − c_u0) / c_u1 (§II-B)."""

    def __init__(self, design: DesignParams) -> None:
        self._inv_cf = 1.0 / design.thrust_coefficient_N_s2
        self._c0 = design.esc_offset_rad_s
        self._inv_c1 = 1.0 / design.esc_gain_rad_s

    def rotor_speed(self, f: Vec4) -> Vec4:
        """Target rotor speeds [rad/s] of thrusts f [N] (f >= 0)."""
        s = self._inv_cf
        return (math.sqrt(f[0] * s), math.sqrt(f[1] * s), math.sqrt(f[2] * s),
                math.sqrt(f[3] * s))

    def command(self, omega_tar: Vec4) -> Vec4:
        """ESC inputs u in [0, 1] of target speeds [rad/s]."""
        c0, s = self._c0, self._inv_c1
        w0, w1, w2, w3 = omega_tar
        u0, u1, u2, u3 = (w0 - c0) * s, (w1 - c0) * s, (w2 - c0) * s, (w3 - c0) * s
        return (0.0 if u0 < 0.0 else 1.0 if u0 > 1.0 else u0,
                0.0 if u1 < 0.0 else 1.0 if u1 > 1.0 else u1,
                0.0 if u2 < 0.0 else 1.0 if u2 > 1.0 else u2,
                0.0 if u3 < 0.0 else 1.0 if u3 > 1.0 else u3)


def _four(v: float | Vec4, name: str) -> Vec4:
    if isinstance(v, int | float):
        return (float(v),) * 4  # type: ignore[return-value]
    t = tuple(float(x) for x in v)
    if len(t) != 4:
        raise ValueError(f"{name}: need one value or 4 (one per rotor), got {v!r}")
    return t  # type: ignore[return-value]

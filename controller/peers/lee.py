"""Lee, Leok and McClamroch's geometric tracking control on SO(3) (CDC 2010, arXiv:1003.2005),
as a peer of the paper's baseline (24) for the comparison (notes/control_plant.md §6.2).

With R = R_NB (body -> NED), the desired R_d = R_NC of the generator command and the body
rate Ω = ᴮω:

    e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨                        attitude error
    e_Ω = Ω − Rᵀ R_d Ω_d                               rate error (the paper's ᴮω_BC (16))
    M   = −k_R e_R − k_Ω e_Ω + Ω × J Ω − J (Ω̂ Rᵀ R_d Ω_d − Rᵀ R_d Ω̇_d)

In quaternions, with q_e = q̄_c ⊗ q (14) so that R_dᵀ R = ρ(q_e): e_R = 2 e0 ε = sin θ · n
for an error of angle θ about the unit axis n, whichever sign q_e has. So this law is
continuous on SO(3) and needs no (·)⁺: it has no unwinding and no switch, at the price of an
error that fades near θ = π (its antipodal equilibria are unstable, so the convergence is
almost global, Lee et al. Prop. 1). The feed-forward is the paper's derived one:
−J(Ω × R_BC ω_c − R_BC ω̇_c) = J(R_BC ω̇_c − ω × ᴮω_C).

Gains, matrices diagonal in the principal axes (the design inertia J_D):

    k_R = J_D ω_n²,   k_Ω = 2 ζ ω_n J_D

so that with J_D = J the closed loop is ė_Ω = −ω_n² e_R − 2ζω_n e_Ω on every axis: for small
errors (e_R ≈ θ n, the rotation vector) a second-order loop of natural frequency ω_n and
damping ζ. The paper's nominal loop (25) is α̈ + k_ω α̇ + (k_q/2) α = 0 (paper_errata.md
note 4), so its bandwidth is matched by ω_n = √(k_q / 2) and ζ = k_ω / (2 ω_n): with the
paper's defaults k_q = 300 1/s², k_ω = 17 1/s, ω_n = 12.25 rad/s and ζ = 0.694 (LEE_WN,
LEE_ZETA). For orientation, the gains of Lee et al.'s example (m = 4.34 kg,
J = diag(0.082, 0.0845, 0.1377) kg m², k_R = 8.81, k_Ω = 2.54, as reproduced in
notes/control_plant.md §6.2) are ω_n ≈ 10.4 rad/s, ζ ≈ 1.5 on roll.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from controller.law.param_table import ParamSpec
from controller.law.params import DesignParams
from controller.law.quat import Quat, Vec3, command_in_body
from controller.peers.common import check_finite

DEFAULT_WN_RAD_S = 12.25  # √(k_q / 2) with the paper's k_q = 300 1/s²
DEFAULT_ZETA = 0.694  # k_ω / (2 ω_n) with the paper's k_ω = 17 1/s

LEE_PARAM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("LEE_WN", DEFAULT_WN_RAD_S, 0.5, 200.0, "rad/s",
              "Lee SO(3) law natural frequency: k_R = J_D wn^2"),
    ParamSpec("LEE_ZETA", DEFAULT_ZETA, 0.05, 5.0, "1",
              "Lee SO(3) law damping: k_Omega = 2 zeta wn J_D"),
)


@dataclass(frozen=True)
class LeeGains:
    """ω_n [rad/s] and ζ of the matched second-order loop (module docstring)."""

    wn_rad_s: float = DEFAULT_WN_RAD_S
    zeta: float = DEFAULT_ZETA

    def __post_init__(self) -> None:
        check_finite("LeeGains", (self.wn_rad_s, self.zeta))
        if not self.wn_rad_s > 0.0 or not self.zeta > 0.0:
            raise ValueError(
                f"LeeGains: wn_rad_s = {self.wn_rad_s!r}, zeta = {self.zeta!r}: both must be > 0"
            )


def lee_gains(get: Callable[[str], float]) -> LeeGains:
    """The gains from a parameter getter (``FlightCore.params.get``) by LEE_PARAM_SPECS names."""
    return LeeGains(float(get("LEE_WN")), float(get("LEE_ZETA")))


class LeeGeometric:
    """The geometric SO(3) tracking law (module docstring); an ``AttitudeLaw``.

    design : the controller's model (J_D); gains : LeeGains.

    After ``torque`` the attributes ``e_R`` (dimensionless, sin θ · n) and ``e_W``
    (e_Ω [rad/s]) hold that tick's errors, body components.
    """

    name = "lee"

    def __init__(self, design: DesignParams, gains: LeeGains | None = None) -> None:
        self.jx, self.jy, self.jz = (float(j) for j in design.inertia_kg_m2)
        self.gains = gains if gains is not None else LeeGains()
        self.set_gains(self.gains)
        self.e_R: Vec3 = (0.0, 0.0, 0.0)
        self.e_W: Vec3 = (0.0, 0.0, 0.0)

    def set_gains(self, gains: LeeGains) -> None:
        """k_R = J_D ω_n², k_Ω = 2ζω_n J_D, per axis (the law has no other state)."""
        self.gains = gains
        wn, z = gains.wn_rad_s, gains.zeta
        a, b = wn * wn, 2.0 * z * wn
        self.k_R: Vec3 = (self.jx * a, self.jy * a, self.jz * a)
        self.k_W: Vec3 = (self.jx * b, self.jy * b, self.jz * b)

    def update_gains(self, get: Callable[[str], float]) -> None:
        """Re-read LEE_WN, LEE_ZETA from a parameter getter."""
        self.set_gains(lee_gains(get))

    def reset(self) -> None:
        """Nothing to forget: the law is static (no switch, no integrator)."""
        self.e_R = (0.0, 0.0, 0.0)
        self.e_W = (0.0, 0.0, 0.0)

    def torque(self, q: Quat, omega_B: Vec3, q_c: Quat, omega_c_C: Vec3,
               omega_c_dot_C: Vec3) -> Vec3:
        """M [N m, body FRD] for the estimate (q, ω) and the command (q_c, ᶜω_c, ᶜω̇_c)."""
        # q_e = q̄_c ⊗ q: R_dᵀ R = ρ(q_e); ᴮω_C = Rᵀ R_d Ω_d = ρ(q_e)ᵀ ᶜω_c, likewise ᶜω̇_c
        ew, ex, ey, ez, bcx, bcy, bcz, adx, ady, adz = command_in_body(
            q, q_c, omega_c_C, omega_c_dot_C)
        # e_R = ½(ρ(q_e) − ρ(q_e)ᵀ)^∨ = 2 e0 ε
        s = 2.0 * ew
        rx, ry, rz = s * ex, s * ey, s * ez
        wx, wy, wz = omega_B
        # e_Ω = Ω − ᴮω_C
        ox, oy, oz = wx - bcx, wy - bcy, wz - bcz
        self.e_R = (rx, ry, rz)
        self.e_W = (ox, oy, oz)
        jx, jy, jz = self.jx, self.jy, self.jz
        kr, kw = self.k_R, self.k_W
        # M = −k_R e_R − k_Ω e_Ω + Ω × JΩ + J (R_BC ω̇_c − Ω × ᴮω_C)
        hx, hy, hz = jx * wx, jy * wy, jz * wz
        return (
            -kr[0] * rx - kw[0] * ox + (wy * hz - wz * hy)
            + jx * (adx - (wy * bcz - wz * bcy)),
            -kr[1] * ry - kw[1] * oy + (wz * hx - wx * hz)
            + jy * (ady - (wz * bcx - wx * bcz)),
            -kr[2] * rz - kw[2] * oz + (wx * hy - wy * hx)
            + jz * (adz - (wx * bcy - wy * bcx)),
        )

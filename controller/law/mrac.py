"""MRAC augmentation of the baseline (paper §III-D2, eqs. 27–43), in the derived form.

Plant model (28): ω̇ = Θ Φ(ω) + Λ τ_c + τ_d, Θ = diag(θ1, θ2, θ3) of (27), Λ = diag(λ) ≻ 0,
Φ = −(ω_y ω_z, ω_x ω_z, ω_x ω_y), τ_d an angular-acceleration disturbance [rad/s²]; design
values Θ_D (from J_D) and Λ_D = J_D⁻¹.

Adaptive law (32) with Λ̂ entering inverted (paper_errata.md note 5):
    τ_c = Λ̂⁻¹ [J_D⁻¹ τ_b − (Θ̂ − Θ_D) Φ − τ̂_d]

State predictor (36), with the hedged control τ*_c of (37) (errata note 6):
    ω̇^m = −k_e e + Θ̂ Φ + Λ̂ τ*_c + τ̂_d,      e := ω^m − ω
which makes the error dynamics ė = −k_e e + Θ̃ Φ + Λ̃ τ*_c + τ̃_d (errata note 2: not (30);
P = I belongs to −k_e I, k_e > 0 is required, A_m and r never appear).

Update laws (35) and (43), derived signs (errata note 1; the printed "−σ|e|(Θ̂ − Θ_D)" and
"−k_F F n" push away from Θ_D and from F = 0):
    Θ̂̇ = Proj(Θ̂, −Γ_Θ [Φ ⊙ e + σ_Θ ‖e‖ (Θ̂ − Θ_D) + k_F F(Θ̂) n(Θ̂)])      (35), (43)
    ℓ̇  = Proj(ℓ,  −γ_ℓ [Λ_D τ*_c ⊙ e + σ_Λ ‖e‖ (ℓ − 1)]),   Λ̂ = diag(ℓ) Λ_D
    τ̂̇_d = Proj(τ̂_d, −γ_τ [e + σ_τ ‖e‖ τ̂_d])
Λ̂ is adapted through ℓ = Λ̂/Λ_D, i.e. Γ_Λ = γ_ℓ Λ_D² (errata note 5: λ ~ 1/J ~ 150–260 here),
with ℓ in [ℓ_min, ℓ_max], ℓ_min > 0, so Λ̂ stays positive definite. Proj acts on the update
itself (θ̇ = Proj(θ, rate)); Θ̂ stays in the cube |θ_i| <= θ_max < 1 (38) and is pulled onto the
smelt petal Σ (41) by F(Θ) = θ1θ2θ3 + θ1 + θ2 + θ3 (40) along its normal n = ∇F/‖∇F‖ (42).

Discretization per tick k (forward Euler, projection per component, then a hard clip):
``observe(ω_k)`` forms e_k = ω^m_k − ω_k and updates the estimates with the hedged control of
the previous tick (the one that produced ω_k); ``control(τ_b)`` gives τ_c (32);
``predict(τ*_k)`` advances ω^m to the next tick.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from controller.law.params import DesignParams
from controller.law.projection import box_terms
from controller.law.quat import Vec3


class MracGains(NamedTuple):
    """Gains and bounds of the augmentation (names as the parameter table's)."""

    k_e: float = 30.0
    gamma_theta: float = 2.0
    gamma_ell: float = 0.3
    gamma_tau: float = 200.0
    sigma_theta: float = 0.1
    sigma_ell: float = 0.1
    sigma_tau: float = 0.01
    k_f: float = 1.0
    theta_max: float = 0.98
    ell_min: float = 0.25
    ell_max: float = 3.0
    tau_d_max: float = 60.0
    eps: float = 0.1


def smelt_petal(theta: Vec3) -> float:
    """F(Θ) = θ1θ2θ3 + θ1 + θ2 + θ3 (40); zero for every physical diagonal inertia."""
    t1, t2, t3 = theta
    return t1 * t2 * t3 + t1 + t2 + t3


def smelt_petal_normal(theta: Vec3) -> Vec3:
    """n(Θ) = ∇F/‖∇F‖ (42), ∇F = (1 + θ2θ3, 1 + θ1θ3, 1 + θ1θ2) (nonzero in the cube)."""
    t1, t2, t3 = theta
    gx, gy, gz = 1.0 + t2 * t3, 1.0 + t1 * t3, 1.0 + t1 * t2
    n = math.sqrt(gx * gx + gy * gy + gz * gz)
    return (gx / n, gy / n, gz / n)


def regressor(omega: Vec3) -> Vec3:
    """Φ(ω) = −(ω_z ω_y, ω_x ω_z, ω_x ω_y) of (28)."""
    wx, wy, wz = omega
    return (-wy * wz, -wx * wz, -wx * wy)


class Mrac:
    """The adaptive augmentation: estimates Θ̂, Λ̂ (via ℓ), τ̂_d and the predictor ω^m.

    design : J_D (and hence Θ_D, Λ_D); gains : MracGains; dt_s : tick [s].
    """

    def __init__(self, design: DesignParams, gains: MracGains, dt_s: float) -> None:
        if not gains.k_e > 0.0:
            raise ValueError(f"MRAC k_e = {gains.k_e!r} must be > 0 (errata note 2)")
        if not 0.0 < gains.ell_min < 1.0 <= gains.ell_max:
            raise ValueError(
                f"MRAC bounds of Λ̂/Λ_D [{gains.ell_min}, {gains.ell_max}] must satisfy "
                "0 < min < 1 <= max"
            )
        if not 0.0 < gains.theta_max < 1.0:
            raise ValueError(f"MRAC θ_max = {gains.theta_max!r} must be in (0, 1) (38)")
        self.design = design
        self.dt = dt_s
        self.j_d = design.inertia_kg_m2
        self.lambda_d = design.lambda_D
        self.set_gains(gains)
        self.reset((0.0, 0.0, 0.0))

    def set_gains(self, gains: MracGains) -> None:
        """New gains and bounds (the estimates are kept, clipped into the new bounds)."""
        self.g = gains
        tm = gains.theta_max
        # the projection's box constants (controller.law.projection.box_terms) of each bound
        self._box_theta = box_terms(-tm, tm, gains.eps)
        self._box_ell = box_terms(gains.ell_min, gains.ell_max, gains.eps)
        self._box_tau = box_terms(-gains.tau_d_max, gains.tau_d_max, gains.eps)
        # Θ_D itself must lie inside the cube for the e-modification to pull somewhere valid
        self.theta_d: Vec3 = tuple(min(max(t, -tm), tm) for t in self.design.theta_D)  # type: ignore[assignment]
        for name, lo, hi in (("theta_hat", -tm, tm), ("ell", gains.ell_min, gains.ell_max),
                             ("tau_d_hat", -gains.tau_d_max, gains.tau_d_max)):
            values = getattr(self, name, None)
            if values is not None:
                values[:] = [min(max(v, lo), hi) for v in values]

    # -- state ---------------------------------------------------------------------------
    def reset(self, omega: Vec3) -> None:
        """Estimates at their design values, predictor at ``omega`` (e = 0)."""
        self.theta_hat: list[float] = list(self.theta_d)
        self.ell: list[float] = [1.0, 1.0, 1.0]
        self.tau_d_hat: list[float] = [0.0, 0.0, 0.0]
        self.omega_m: list[float] = [float(omega[0]), float(omega[1]), float(omega[2])]
        self.e: Vec3 = (0.0, 0.0, 0.0)
        self._phi: Vec3 = (0.0, 0.0, 0.0)
        self._tau_star_prev: Vec3 | None = None

    @property
    def lambda_hat(self) -> Vec3:
        """Λ̂ = ℓ Λ_D [1/(kg m²)]."""
        ld = self.lambda_d
        return (self.ell[0] * ld[0], self.ell[1] * ld[1], self.ell[2] * ld[2])

    def idle(self, omega: Vec3, tau_star: Vec3) -> None:
        """Adaptation off: estimates frozen, predictor held on the plant (e = 0), so that
        switching on starts without a transient."""
        self.omega_m[0], self.omega_m[1], self.omega_m[2] = omega
        self.e = (0.0, 0.0, 0.0)
        self._tau_star_prev = tau_star

    # -- per tick ------------------------------------------------------------------------
    def observe(self, omega: Vec3) -> None:
        """e = ω^m − ω, then one step of the update laws (35), (43).

        Each component: θ ← clip(θ + Δt Proj(θ, rate)), the projection
        (``controller.law.projection.proj_box``) written out here, as this runs every tick.
        """
        g = self.g
        dt = self.dt
        wx, wy, wz = omega
        om = self.omega_m
        ex, ey, ez = om[0] - wx, om[1] - wy, om[2] - wz
        e = (ex, ey, ez)
        self.e = e
        en = math.sqrt(ex * ex + ey * ey + ez * ez)
        phi = (-wy * wz, -wx * wz, -wx * wy)
        self._phi = phi
        # Θ̂ with the smelt-petal pull (43)
        th = self.theta_hat
        td = self.theta_d
        t1, t2, t3 = th
        f_val = t1 * t2 * t3 + t1 + t2 + t3
        gx, gy, gz = 1.0 + t2 * t3, 1.0 + t1 * t3, 1.0 + t1 * t2
        gn = math.sqrt(gx * gx + gy * gy + gz * gz)
        kfn = g.k_f * f_val / gn
        nvec = (gx * kfn, gy * kfn, gz * kfn)
        gth, sth, tmax = g.gamma_theta, g.sigma_theta * en, g.theta_max
        c, one_eps, r2, eps_r2 = self._box_theta
        for i in range(3):
            ti = th[i]
            rate = -gth * (phi[i] * e[i] + sth * (ti - td[i]) + nvec[i])
            d = ti - c
            f = (one_eps * d * d - r2) / eps_r2
            if f > 0.0 and rate * d > 0.0:
                rate = rate * (1.0 - f) if f < 1.0 else 0.0
            t = ti + dt * rate
            th[i] = -tmax if t < -tmax else tmax if t > tmax else t
        # Λ̂ through ℓ, with the hedged control that produced this ω
        ts = self._tau_star_prev
        if ts is not None:
            ell = self.ell
            ld = self.lambda_d
            gl, sl, lmin, lmax = g.gamma_ell, g.sigma_ell * en, g.ell_min, g.ell_max
            c, one_eps, r2, eps_r2 = self._box_ell
            for i in range(3):
                li = ell[i]
                rate = -gl * (ld[i] * ts[i] * e[i] + sl * (li - 1.0))
                d = li - c
                f = (one_eps * d * d - r2) / eps_r2
                if f > 0.0 and rate * d > 0.0:
                    rate = rate * (1.0 - f) if f < 1.0 else 0.0
                t = li + dt * rate
                ell[i] = lmin if t < lmin else lmax if t > lmax else t
        # τ̂_d
        tdh = self.tau_d_hat
        gt, st, dmax = g.gamma_tau, g.sigma_tau * en, g.tau_d_max
        if dmax > 0.0:
            c, one_eps, r2, eps_r2 = self._box_tau
            for i in range(3):
                di = tdh[i]
                rate = -gt * (e[i] + st * di)
                d = di - c
                f = (one_eps * d * d - r2) / eps_r2
                if f > 0.0 and rate * d > 0.0:
                    rate = rate * (1.0 - f) if f < 1.0 else 0.0
                t = di + dt * rate
                tdh[i] = -dmax if t < -dmax else dmax if t > dmax else t

    def control(self, tau_b: Vec3) -> Vec3:
        """τ_c of (32) (errata note 5 form), from τ_b and the current estimates [N m]."""
        phi = self._phi
        th, td, tdh, ell, jd = self.theta_hat, self.theta_d, self.tau_d_hat, self.ell, self.j_d
        return (
            (tau_b[0] - jd[0] * ((th[0] - td[0]) * phi[0] + tdh[0])) / ell[0],
            (tau_b[1] - jd[1] * ((th[1] - td[1]) * phi[1] + tdh[1])) / ell[1],
            (tau_b[2] - jd[2] * ((th[2] - td[2]) * phi[2] + tdh[2])) / ell[2],
        )

    def predict(self, tau_star: Vec3) -> None:
        """ω^m ← ω^m + Δt (−k_e e + Θ̂Φ + Λ̂ τ*_c + τ̂_d)  (36) with the hedged τ*_c (37)."""
        dt = self.dt
        ke = self.g.k_e
        e = self.e
        phi = self._phi
        th, ell, ld, tdh = self.theta_hat, self.ell, self.lambda_d, self.tau_d_hat
        om = self.omega_m
        om[0] += dt * (-ke * e[0] + th[0] * phi[0] + ell[0] * ld[0] * tau_star[0] + tdh[0])
        om[1] += dt * (-ke * e[1] + th[1] * phi[1] + ell[1] * ld[1] * tau_star[1] + tdh[1])
        om[2] += dt * (-ke * e[2] + th[2] * phi[2] + ell[2] * ld[2] * tau_star[2] + tdh[2])
        self._tau_star_prev = tau_star

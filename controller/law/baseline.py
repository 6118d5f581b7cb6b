"""Baseline attitude control law (paper §III-D1, eq. 24), and the interface of a control law.

Error quaternion (14) q_e = q̄_c ⊗ q (B -> C), error rate (16) ᴮω_BC = ω − R_BC ᶜω_C.
The derived baseline (paper_errata.md note 3; the transport term of (18)–(19) has the
opposite sign to the printed (24)):

    τ_b = ω × J_D ω + J_D (R_BC ᶜω̇_C − ω × ᴮω_C − k_q log_v q_e⁺ − k_ω ᴮω_BC)     (24, derived)

printed:  τ_b = ω × J_D ω + J_D (ᴮω̇_C + ω × ᴮω_C − k_q log_v q_e⁺ − k_ω ω_BC)       (24)

With J_D = J this gives the nominal closed loop (25): ω̇_BC = −k_q log_v q_e⁺ − k_ω ω_BC, whose
Lyapunov function, with (8) corrected (½ d/dt‖q‖² = 2ωᵀ log_v q⁺, errata note 4), is
V = ¼ k_q ‖q_e‖²_SO(3) + ½ ‖ω_BC‖² = k_q |log_v q_e⁺|² + ½ ‖ω_BC‖² with V̇ = −k_ω ‖ω_BC‖²
(the printed (26), ½ k_q ‖q_e‖², is not monotone under (25)). The (·)⁺ is the memoryless (5)
or the Mayhew–Sanfelice–Teel hysteretic switch.

A control law is pluggable (``AttitudeLaw``): estimate + command in, baseline torque out.
MRAC augments the paper's law; peers (PX4's cascade, Lee's SO(3) law) share the estimator,
generator, allocation and height hold.
"""

from __future__ import annotations

from typing import Protocol

from controller.law.quat import HystereticSwitch, Quat, Vec3, command_in_body, log_v, positive


class AttitudeLaw(Protocol):
    """A control law computing the baseline torque τ_b [N m, body FRD]."""

    name: str

    def reset(self) -> None:
        """Forget internal state (switch memory, integrators) before a new flight."""
        ...

    def torque(self, q: Quat, omega_B: Vec3, q_c: Quat, omega_c_C: Vec3,
               omega_c_dot_C: Vec3) -> Vec3:
        """Baseline torque for estimate (q, ω) and command (q_c, ω_c, ω̇_c)."""
        ...


class PaperBaseline:
    """The baseline law (24), derived form.

    inertia_kg_m2 : diag(J_D); k_q [1/s²], k_w [1/s] : gains of (24);
    switch : HystereticSwitch for q_e⁺, or None for the memoryless (5).

    After ``torque`` the attributes ``log_e`` (log_v q_e⁺), ``omega_bc`` (ᴮω_BC) and
    ``nu`` (the commanded angular acceleration J_D⁻¹(τ_b − ω × J_D ω)) hold that tick's values.
    """

    name = "paper"

    def __init__(self, inertia_kg_m2: Vec3, k_q: float, k_w: float,
                 switch: HystereticSwitch | None = None) -> None:
        if not k_q >= 0.0 or not k_w >= 0.0:
            raise ValueError(f"baseline gains k_q = {k_q!r}, k_w = {k_w!r} must be >= 0")
        self.jx, self.jy, self.jz = (float(j) for j in inertia_kg_m2)
        self.k_q = float(k_q)
        self.k_w = float(k_w)
        self.switch = switch
        self.log_e: Vec3 = (0.0, 0.0, 0.0)
        self.omega_bc: Vec3 = (0.0, 0.0, 0.0)
        self.nu: Vec3 = (0.0, 0.0, 0.0)

    def reset(self) -> None:
        if self.switch is not None:
            self.switch.reset()

    def torque(self, q: Quat, omega_B: Vec3, q_c: Quat, omega_c_C: Vec3,
               omega_c_dot_C: Vec3) -> Vec3:
        # (14) q_e = q̄_c ⊗ q; R_BC ᶜω_C and R_BC ᶜω̇_C
        ew, ex, ey, ez, bcx, bcy, bcz, adx, ady, adz = command_in_body(
            q, q_c, omega_c_C, omega_c_dot_C)
        qe = (ew, ex, ey, ez)
        qe = self.switch.apply(qe) if self.switch is not None else positive(qe)
        lx, ly, lz = log_v(qe)
        wx, wy, wz = omega_B
        # (16) ω_BC = ω − R_BC ω_C
        ox, oy, oz = wx - bcx, wy - bcy, wz - bcz
        kq, kw = self.k_q, self.k_w
        # ν = R_BC ω̇_C − ω × ᴮω_C − k_q log_v q_e⁺ − k_ω ω_BC   (errata note 3)
        nx = adx - (wy * bcz - wz * bcy) - kq * lx - kw * ox
        ny = ady - (wz * bcx - wx * bcz) - kq * ly - kw * oy
        nz = adz - (wx * bcy - wy * bcx) - kq * lz - kw * oz
        self.log_e = (lx, ly, lz)
        self.omega_bc = (ox, oy, oz)
        self.nu = (nx, ny, nz)
        jx, jy, jz = self.jx, self.jy, self.jz
        # τ_b = ω × J_D ω + J_D ν
        hx, hy, hz = jx * wx, jy * wy, jz * wz
        return (
            (wy * hz - wz * hy) + jx * nx,
            (wz * hx - wx * hz) + jy * ny,
            (wx * hy - wy * hx) + jz * nz,
        )

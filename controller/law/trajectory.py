"""Trajectory generator (paper §III-B, eq. 20): from the piecewise-constant reference q_r to a
twice differentiable command (q_c, ω_c, ω̇_c).

    q̇_c = ½ q_c ⊗ (0, ω_c)                        (7)
    ω̇_c = u_c = −2 ω0² log_v(q̄_r ⊗ q_c)⁺ − 2 D ω0 ω_c − ν_h     (20), hedged by ν_h

ω_c and ω̇_c are in command-frame (C) components. For an eigenaxis rest-to-rest motion the
exponential coordinates α = 2 log_v(q̄_r ⊗ q_c) obey α̈ + 2Dω0 α̇ + ω0² α = 0 (21): the factor 2
of (20) compensates log_v being half the angle (paper_errata.md note 4), so (21) holds as
printed.

ν_h is the pseudo-control hedge of (37) (the part of the commanded angular acceleration the
actuators did not deliver, in C components): the state (q_c, ω_c) integrates u_c − ν_h,
while the ω̇_c handed to the controller as feed-forward is u_c (Johnson & Calise [11]: the
reference model's unhedged output is the feed-forward). The paper does not hedge the
generator; with a hedge the error against q_c stops being a fair metric (paper_errata.md
note 6), so the flight core passes ν_h = 0 unless ATT_TG_HEDGE is set.

Discretization: ω_c by explicit Euler, q_c by the exact exponential of the mean rate over the
tick (second order). The (·)⁺ is the memoryless (5) or a hysteretic switch.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from controller.law.quat import HystereticSwitch, Quat, Vec3, log_v, positive
from hil_bridge.records import record_factory


class Command(NamedTuple):
    """The generator's output at one tick: q_c (C -> NED), ω_c and ω̇_c in C components."""

    q_c: Quat
    omega_c_rad_s: Vec3
    omega_c_dot_rad_s2: Vec3


_new_command = record_factory(Command)  # every tick


class TrajectoryGenerator:
    """Second-order command filter on S³ (20).

    omega0_rad_s : bandwidth ω0; damping : D; dt_s : tick;
    switch : HystereticSwitch for (·)⁺, or None for the memoryless (5).
    """

    def __init__(self, omega0_rad_s: float, damping: float, dt_s: float,
                 switch: HystereticSwitch | None = None) -> None:
        self.set_gains(omega0_rad_s, damping)
        if not dt_s > 0.0:
            raise ValueError(f"tick dt_s = {dt_s!r} must be > 0")
        self.dt = dt_s
        self.switch = switch
        self.q_c: Quat = (1.0, 0.0, 0.0, 0.0)
        self.omega_c: Vec3 = (0.0, 0.0, 0.0)

    def set_gains(self, omega0_rad_s: float, damping: float) -> None:
        """The gains of (20), k_q = 2 ω0² and k_ω = 2 D ω0 (the state is kept)."""
        if not omega0_rad_s > 0.0 or not damping > 0.0:
            raise ValueError(f"generator ω0 = {omega0_rad_s!r}, D = {damping!r}: both > 0")
        self.k_q = 2.0 * omega0_rad_s * omega0_rad_s
        self.k_w = 2.0 * damping * omega0_rad_s

    def reset(self, q_c: Quat, omega_c_rad_s: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Start from the command ``q_c`` (e.g. the current estimate) at rate ``omega_c``."""
        self.q_c = positive(q_c)
        self.omega_c = (float(omega_c_rad_s[0]), float(omega_c_rad_s[1]),
                        float(omega_c_rad_s[2]))
        if self.switch is not None:
            self.switch.reset()

    def acceleration(self, q_r: Quat, q_c: Quat, omega_c: Vec3) -> Vec3:
        """u_c of (20) for a given state (no hedge; memoryless or current switch state)."""
        rw, rx, ry, rz = q_r
        cw, cx, cy, cz = q_c
        # q̄_r ⊗ q_c
        e = (rw * cw + rx * cx + ry * cy + rz * cz,
             rw * cx - rx * cw - ry * cz + rz * cy,
             rw * cy + rx * cz - ry * cw - rz * cx,
             rw * cz - rx * cy + ry * cx - rz * cw)
        e = self.switch.apply(e) if self.switch is not None else positive(e)
        lx, ly, lz = log_v(e)
        kq, kw = self.k_q, self.k_w
        return (-kq * lx - kw * omega_c[0], -kq * ly - kw * omega_c[1],
                -kq * lz - kw * omega_c[2])

    def step(self, q_r: Quat, hedge_C: Vec3 = (0.0, 0.0, 0.0)) -> Command:
        """The command for this tick, then advance the state to the next tick.

        q_r : reference (NED <- R); hedge_C : ν_h in C components [rad/s²].
        """
        q_c = self.q_c
        wx, wy, wz = self.omega_c
        ux, uy, uz = self.acceleration(q_r, q_c, (wx, wy, wz))
        cmd = _new_command((q_c, (wx, wy, wz), (ux, uy, uz)))
        # the state integrates u_c − ν_h; the feed-forward ω̇_c stays the unhedged u_c
        # (Johnson & Calise: feeding the hedged acceleration forward would close a loop of
        # one tick on ω̇_c itself through ν_h)
        ux -= hedge_C[0]
        uy -= hedge_C[1]
        uz -= hedge_C[2]
        dt = self.dt
        nx, ny, nz = wx + dt * ux, wy + dt * uy, wz + dt * uz
        self.omega_c = (nx, ny, nz)
        # q_c ⊗ exp_v(ω̄ dt / 2), ω̄ the mean rate over the tick
        h = 0.25 * dt
        vx, vy, vz = (wx + nx) * h, (wy + ny) * h, (wz + nz) * h
        a2 = vx * vx + vy * vy + vz * vz
        if a2 < 1e-12:
            c = 1.0 - 0.5 * a2
            f = 1.0 - a2 / 6.0
        else:
            a = math.sqrt(a2)
            c = math.cos(a)
            f = math.sin(a) / a
        vx, vy, vz = f * vx, f * vy, f * vz
        qw, qx, qy, qz = q_c
        nw = qw * c - qx * vx - qy * vy - qz * vz
        nqx = qw * vx + qx * c + qy * vz - qz * vy
        nqy = qw * vy - qx * vz + qy * c + qz * vx
        nqz = qw * vz + qx * vy - qy * vx + qz * c
        n = 1.0 / math.sqrt(nw * nw + nqx * nqx + nqy * nqy + nqz * nqz)
        self.q_c = (nw * n, nqx * n, nqy * n, nqz * n)
        return cmd

"""Pseudo-control hedging (37): the control actually achieved through the motor model.

(τ*_c, F*_z) = M · c_f,D (G_M(s) √(f̄ / c_f,D))²  (paper eq. 37 with (11)–(13)):
the saturated rotor thrusts f̄ of the allocation (22) are turned into target rotor speeds,
passed through the first-order lag G_M = 1/(T_M s + 1) of (11) on rotor speed, squared
into thrust (12) and mapped back to a wrench by M (13). All with the DESIGN model
(paper_errata.md note 6): it is what the controller believes the rotors deliver, and it
replaces τ_c in the state predictor (36) and in the Λ̂ update (35), so that saturation and
motor lag do not wind up the adaptation (Johnson & Calise [11]).

Discretization: the lag is integrated exactly for a command held over one tick,
ω ← ω + (1 − e^{−Δt/T_M})(ω_tar − ω). ``step`` returns the wrench over the tick the command
is applied in; ``timing`` says which speed carries it (see TIMINGS).
"""

from __future__ import annotations

import math

from controller.law.allocation import Allocator, Vec4
from controller.law.params import DesignParams

# Which rotor speed carries the thrust over a tick: at its start (the plant applies the speed
# it has, then lets the lag act: PyBullet plant, one physics step per tick), at its end, or
# the mean of the two.
TIMINGS = ("start", "end", "mid")


class MotorModel:
    """Design-model rotor speeds, for the achieved control τ*_c of (37).

    design : c_f,D and T_M,D; allocator : its M (13); dt_s : tick [s].
    """

    def __init__(self, design: DesignParams, allocator: Allocator, dt_s: float,
                 *, timing: str = "start") -> None:
        if not dt_s > 0.0:
            raise ValueError(f"tick dt_s = {dt_s!r} must be > 0")
        tm = design.motor_time_constant_s
        self._alpha = 1.0 if tm == 0.0 else 1.0 - math.exp(-dt_s / tm)
        self._cf = design.thrust_coefficient_N_s2
        self._inv_cf = 1.0 / self._cf
        self._alloc = allocator
        if timing not in TIMINGS:
            raise ValueError(f"motor model timing {timing!r}: allowed {', '.join(TIMINGS)}")
        self._timing = TIMINGS.index(timing)
        self.omega_rad_s: list[float] = [0.0, 0.0, 0.0, 0.0]

    def reset_to_thrust(self, f: Vec4) -> None:
        """Set the modelled rotor speeds to those that produce thrusts ``f`` [N]."""
        s = self._inv_cf
        self.omega_rad_s = [math.sqrt(max(0.0, fi) * s) for fi in f]

    def reset_to_speed(self, omega_rad_s: Vec4) -> None:
        self.omega_rad_s = [float(w) for w in omega_rad_s]

    def thrusts(self) -> Vec4:
        """Modelled rotor thrusts c_f,D ω² [N] now."""
        cf = self._cf
        w = self.omega_rad_s
        return (cf * w[0] * w[0], cf * w[1] * w[1], cf * w[2] * w[2], cf * w[3] * w[3])

    def step(self, omega_tar_rad_s: Vec4) -> Vec4:
        """Advance one tick with target speeds ω_tar (from the saturated f̄); return the
        achieved (τ*x, τ*y, τ*z, F*_z) over the tick [N m, N]."""
        a = self._alpha
        cf = self._cf
        w = self.omega_rad_s
        p0, p1, p2, p3 = w  # the speeds at the start of the tick
        t0, t1, t2, t3 = omega_tar_rad_s
        n0 = p0 + a * (t0 - p0)
        n1 = p1 + a * (t1 - p1)
        n2 = p2 + a * (t2 - p2)
        n3 = p3 + a * (t3 - p3)
        w[0], w[1], w[2], w[3] = n0, n1, n2, n3
        timing = self._timing
        if timing == 0:
            f = (cf * p0 * p0, cf * p1 * p1, cf * p2 * p2, cf * p3 * p3)
        elif timing == 1:
            f = (cf * n0 * n0, cf * n1 * n1, cf * n2 * n2, cf * n3 * n3)
        else:
            f = (cf * 0.5 * (p0 * p0 + n0 * n0), cf * 0.5 * (p1 * p1 + n1 * n1),
                 cf * 0.5 * (p2 * p2 + n2 * n2), cf * 0.5 * (p3 * p3 + n3 * n3))
        return self._alloc.wrench(f)

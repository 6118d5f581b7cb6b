"""Height hold: collective thrust from a height set point, so that pulse missions keep altitude.

    v_sp  = clip((k_p/k_d)(h_sp − h), ±v_max)
    a_cmd = k_d (v_sp − v_up) + k_i ∫(v_sp − v_up) dt              (clipped to ±a_max)

(= k_p (h_sp − h) − k_d v_up while the climb-rate limit is not reached). The integral acts
on the climb-rate error, as PX4's velocity loop does, so a climb at the rate limit winds
nothing up.
    F_z   = m_D (g + a_cmd) / (κ̂ · max(cos φ_tilt, cos_min))       [N, design units]

The weight feed-forward m_D g is in design units. With a design c_f larger than the true one
(paper_errata.md note 8: about 1.3 m g must be commanded) or a payload, the thrust
effectiveness κ = (true thrust)/(m_D × specific force ... ) differs from 1: κ̂ is estimated
from the accelerometer, whose body-z specific force is T/m whatever the vertical motion:
κ̂ ← κ̂ + (Δt/τ_κ)(m_D f_z,up / F*_z − κ̂), with F*_z the collective the design motor model says
the rotors delivered (37) over the tick the sample measured (like PX4's hover-thrust
estimator). The integral then only trims what is left (accelerometer bias). Dividing by the
tilt cosine keeps the vertical component of the thrust during pulses. The integral is
clamped to ±i_max (in m/s²) and frozen while the allocation clips the thrust, or a_cmd is at
its limit, in the direction it would grow (anti-windup).

Offboard (SET_ATTITUDE_TARGET) bypasses the height hold: its normalized thrust t in [0, 1]
is the collective t · 4 c_f,D ω_max² (so 0.5 is about hover for a thrust-to-weight of 2).
"""

from __future__ import annotations

from typing import NamedTuple


class HeightGains(NamedTuple):
    k_p: float = 6.0  # [1/s²]
    k_d: float = 4.0  # [1/s]
    k_i: float = 1.0  # on the climb-rate error [1/s²]
    i_max: float = 5.0  # integral authority [m/s²]
    a_max: float = 6.0  # |a_cmd| limit [m/s²]
    v_max: float = 1.5  # climb / sink rate limit [m/s]
    cos_min: float = 0.5  # lowest tilt cosine of the feed-forward
    kappa_tau_s: float = 0.1  # time constant of the effectiveness estimate (0: κ̂ = 1)


KAPPA_MIN, KAPPA_MAX = 0.5, 2.0


class HeightHold:
    """PID height hold with weight feed-forward over the tilt cosine.

    mass_kg, gravity_m_s2 : design m_D and g; gains : HeightGains; dt_s : tick.
    """

    def __init__(self, mass_kg: float, gravity_m_s2: float, gains: HeightGains,
                 dt_s: float) -> None:
        if not mass_kg > 0.0 or not dt_s > 0.0:
            raise ValueError(f"height hold: mass {mass_kg!r} kg and dt {dt_s!r} s must be > 0")
        self.m = mass_kg
        self.g = gravity_m_s2
        self.gains = gains
        self.dt = dt_s
        self.integral = 0.0  # ∫(v_sp − v_up) dt [m]
        self.kappa = 1.0

    def reset(self) -> None:
        self.integral = 0.0
        self.kappa = 1.0

    def observe(self, specific_force_up_m_s2: float, thrust_achieved_N: float) -> None:
        """Update κ̂ from the body-z specific force (−f_B,z, m/s²) of a sample and the
        modelled collective F*_z [N] that produced it."""
        tau = self.gains.kappa_tau_s
        if not tau > 0.0:
            self.kappa = 1.0
            return
        if thrust_achieved_N <= 0.05 * self.m * self.g or specific_force_up_m_s2 <= 0.0:
            return  # no thrust to compare (idle, free fall): keep the estimate
        ratio = self.m * specific_force_up_m_s2 / thrust_achieved_N
        k = self.kappa + min(1.0, self.dt / tau) * (ratio - self.kappa)
        self.kappa = KAPPA_MIN if k < KAPPA_MIN else KAPPA_MAX if k > KAPPA_MAX else k

    def thrust(self, h_sp: float, h: float, v_up: float, tilt_cos: float,
               clipped: int = 0) -> float:
        """Collective F_z [N] for set point ``h_sp`` and estimate (h, v_up) [m, m/s].

        clipped : +1 if the allocation cut the last thrust from above, −1 from below, 0 not.
        """
        gn = self.gains
        err = h_sp - h
        ki = gn.k_i
        amax = gn.a_max
        kd = gn.k_d
        if kd > 0.0:
            v_sp = gn.k_p / kd * err  # k_p err − k_d v = k_d (v_sp − v)
            vmax = gn.v_max
            v_sp = vmax if v_sp > vmax else -vmax if v_sp < -vmax else v_sp
            ev = v_sp - v_up
            pd = kd * ev
        else:
            ev = err
            pd = gn.k_p * err
        a = pd + ki * self.integral
        # conditional integration: not while the thrust or the command is saturated in the
        # direction the error would push it (anti-windup)
        if (not ((clipped > 0 and ev > 0.0) or (clipped < 0 and ev < 0.0))
                and not ((a >= amax and ev > 0.0) or (a <= -amax and ev < 0.0))):
            self.integral += ev * self.dt
            if ki > 0.0:
                lim = gn.i_max / ki
                if self.integral > lim:
                    self.integral = lim
                elif self.integral < -lim:
                    self.integral = -lim
            a = pd + ki * self.integral
        a = amax if a > amax else -amax if a < -amax else a
        c = tilt_cos if tilt_cos > gn.cos_min else gn.cos_min
        return self.m * (self.g + a) / (c * self.kappa)

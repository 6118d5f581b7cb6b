"""PX4's multicopter attitude cascade, as a peer of the paper's baseline (24) for the comparison
(notes/control_plant.md §6.1; PX4-Autopilot ``mc_att_control/AttitudeControl`` and
``lib/rate_control``).

Outer loop, ``Px4AttitudeP`` (Brescianini, Hehn, D'Andrea 2013, "Nonlinear quadrocopter
attitude control", ETH tech. report; PX4 ``AttitudeControl::update``), with q_d = q_c:

1. tilt first: e_z = R(q) e₃, e_z,d = R(q_d) e₃; q_red = (shortest arc e_z -> e_z,d) ⊗ q, the
   desired attitude reached by tilting only;
2. yaw weight w (MC_YAW_WEIGHT): q_dyaw = canonical(q_red⁻¹ ⊗ q_d) = (cos ψ/2, 0, 0, sin ψ/2),
   q_d ← q_red ⊗ (cos(w acos q_dyaw,0), 0, 0, sin(w asin q_dyaw,3)): the yaw part of the
   error is scaled by w, so a large yaw error does not steal the authority the tilt needs;
3. q_e = q⁻¹ ⊗ q_d, e_q = 2 Im(canonical(q_e)) (2 sin(θ/2) n, the short way);
4. ω_sp = K ⊙ e_q with K_z / w (PX4 compensates the weight), plus the feed-forward of the
   command rate in body components R_BC ᶜω_c (PX4's ``q_rel.rotateVector(omega_command)``),
   then clipped per axis to the rate limits (MC_*RATE_MAX).

Inner loop, ``Px4RatePid`` (PX4 ``RateControl::update`` / ``updateIntegral``), in PX4's
*normalized* torque units (the mixer's input, about [−1, 1]):

    τ_n = P ⊙ (ω_sp − ω) + I_int − D ⊙ ω̇_f + FF ⊙ ω_sp

D acts on the measured angular acceleration only (no derivative kick from set-point steps):
ω̇ = (ω_k − ω_{k−1}) / Δt through PX4's 2nd-order Butterworth (IMU_DGYRO_CUTOFF, 20 Hz). The
integral, updated after the output: on each axis the error is cut to ≤ 0 while the allocator
reports that axis saturated positive (≥ 0 when negative), weighted by
i_factor = max(0, 1 − (e / 400°/s)²), integrated with I Δt and clipped to ±INT_LIM. The yaw
output passes PX4's first-order low-pass (MC_YAW_TQ_CUTOFF, 2 Hz). Defaults are PX4's
(mc_att_control_params, mc_rate_control_params: MC_ROLL_P 6.5, MC_YAW_P 2.8, MC_YAW_WEIGHT 0.4,
MC_ROLLRATE_P 0.15, I 0.2, D 0.003, MC_YAWRATE_P 0.2, I 0.1, INT_LIM 0.3, rate limits 220,
220, 200 °/s; MC_*RATE_K = 1). ω̇_c is not used: PX4's rate loop has no acceleration
feed-forward. Both loops run every tick (PX4 runs the attitude loop at the estimator's rate
and the rate loop at IMU_GYRO_RATEMAX, 400 Hz by default). The gyro low-pass of PX4's sensor
pipeline (IMU_GYRO_CUTOFF) is not part of the law: all three laws get the same ω estimate.

The law uses no inertia, and its torque unit is proportional to T_max = c_f,D ω_max², so a
wrong design c_f,D cancels in the allocation (the rotor commands for a normalized torque do
not depend on it), as on a real PX4 whose mixer works in normalized rotor commands.

Scaling to physical torque, per axis τ_b = τ_n ⊙ τ_unit, with T_max = c_f,D ω_max² and the
rotor offsets l of the design (PX4_TQ_NORM):

* 1, "px4" (default): the torque PX4's own allocator makes of a unit normalized torque on
  this vehicle (ControlAllocationPseudoInverse::updateControlAllocationMatrixScale: the
  mixer is the inverse of the effectiveness matrix with rotor commands in fractions of
  T_max; its roll and pitch columns are divided by the larger √(‖col‖² / (n_nz / 2)), the
  yaw column by max(col)). For the X frame τ_unit = (2√2 T_max l, 2√2 T_max l, 4 c_m T_max)
  = (1.369, 1.369, 0.382) N m for the reference vehicle: a unit roll command moves each
  rotor by T_max / √2, a unit yaw command by T_max. This is how PX4's default gains act on
  this vehicle.
* 0, "authority": τ_unit = the torque authority at mid thrust of
  ``common.torque_authority`` (half the rotors at T_max, half idle): (2 T_max l,
  2 T_max l, 2 c_m T_max) = (0.968, 0.968, 0.191) N m (notes/control_plant.md §6.1 [INF]),
  1/√2 and 1/2 of PX4's unit: PX4's gains then act 30 % (roll, pitch) and 50 % (yaw) softer.

With "px4" the physical roll rate gain is P τ_unit / J_x = 0.15 · 1.369 / 6.5e-3 = 32 1/s, an
inner loop just above the 20 rad/s corner of the 50 ms motor lag, under an outer loop of
6.5 rad/s (about half the paper's ω_n = 12 rad/s); with "authority" 22 1/s, and the 20° step
of tests/peers overshoots 10.4 % instead of 2.6 %.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from controller.law.allocation import mixer_matrix
from controller.law.params import DesignParams, RotorGeometry
from controller.law.quat import Quat, Vec3, command_in_body
from controller.peers.common import torque_authority
from controller.peers.px4_gains import Px4Gains, px4_gains

I_FACTOR_RATE_RAD_S = math.radians(400.0)  # PX4's i_factor reference rate error


def px4_normalized_torque_unit(design: DesignParams, geometry: RotorGeometry) -> Vec3:
    """Torque [N m] per unit of PX4's normalized torque, as PX4's allocator scales its mixer.

    PX4's mixer is the pseudo-inverse of the effectiveness matrix with rotor commands in
    fractions of T_max; updateControlAllocationMatrixScale divides the roll and pitch columns
    by max over both of √(‖col‖² / (n_nz / 2)), the yaw column by max(col). A unit torque
    command then moves rotor i by the normalized column entry times T_max.
    """
    t_max = design.thrust_max_N
    # effectiveness: wrench per rotor command u_i = f_i / T_max; mixer: its inverse
    mix = np.linalg.inv(mixer_matrix(geometry, design.moment_coefficient_m) * t_max)

    def rp_scale(col: np.ndarray) -> float:
        nz = int(np.count_nonzero(np.abs(col) > 1e-3 * np.abs(col).max()))
        return math.sqrt(float(col @ col) / (nz / 2.0))

    rp = max(rp_scale(mix[:, 0]), rp_scale(mix[:, 1]))
    yaw = float(mix[:, 2].max())
    # a unit normalized torque commands u = col / scale, whose wrench is 1 / scale N m
    return (1.0 / rp, 1.0 / rp, 1.0 / yaw)


# -- the attitude P ---------------------------------------------------------------------------
class Px4AttitudeP:
    """PX4's tilt-prioritized quaternion P (module docstring, steps 1-4); static.

    att_p : K (roll, pitch, yaw) [1/s]; yaw_weight : w in [0, 1]; rate_max_rad_s : limits.
    """

    __slots__ = ("kx", "ky", "kz", "lx", "ly", "lz", "yaw_weight")

    def __init__(self, att_p: Vec3, yaw_weight: float, rate_max_rad_s: Vec3) -> None:
        self.yaw_weight = min(max(float(yaw_weight), 0.0), 1.0)
        self.kx, self.ky, kz = (float(k) for k in att_p)
        # compensate the yaw weight rescaling the output (PX4 setProportionalGain)
        self.kz = kz / self.yaw_weight if self.yaw_weight > 1e-4 else kz
        self.lx, self.ly, self.lz = (float(v) for v in rate_max_rad_s)

    def update(self, q: Quat, q_d: Quat, ff_B: Vec3 = (0.0, 0.0, 0.0)) -> Vec3:
        """Rate set point [rad/s, body] for the attitude q and the desired q_d (both
        body -> NED, either sign), plus the body-frame feed-forward rate ``ff_B``."""
        qw, qx, qy, qz = q
        dw, dx, dy, dz = q_d
        # e_z = R(q) e3, e_z,d = R(q_d) e3 (third columns)
        ax = 2.0 * (qx * qz + qw * qy)
        ay = 2.0 * (qy * qz - qw * qx)
        az = 1.0 - 2.0 * (qx * qx + qy * qy)
        bx = 2.0 * (dx * dz + dw * dy)
        by = 2.0 * (dy * dz - dw * dx)
        bz = 1.0 - 2.0 * (dx * dx + dy * dy)
        # shortest arc e_z -> e_z,d (matrix::Quaternion(src, dst))
        cx = ay * bz - az * by
        cy = az * bx - ax * bz
        cz = ax * by - ay * bx
        c = ax * bx + ay * by + az * bz
        if cx * cx + cy * cy + cz * cz < 1e-10 and c < 0.0:
            # opposite vectors: any perpendicular axis (PX4 picks the least-aligned basis axis)
            sx, sy, sz = abs(ax), abs(ay), abs(az)
            if sx < sy:
                px, py, pz = (1.0, 0.0, 0.0) if sx < sz else (0.0, 0.0, 1.0)
            else:
                px, py, pz = (0.0, 1.0, 0.0) if sy < sz else (0.0, 0.0, 1.0)
            rw = 0.0
            rx, ry, rz = ay * pz - az * py, az * px - ax * pz, ax * py - ay * px
        else:
            rw = c + math.sqrt((ax * ax + ay * ay + az * az) * (bx * bx + by * by + bz * bz))
            rx, ry, rz = cx, cy, cz
        n = 1.0 / math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
        rw, rx, ry, rz = rw * n, rx * n, ry * n, rz * n
        if abs(rx) > 1.0 - 1e-5 or abs(ry) > 1.0 - 1e-5:
            # thrust exactly reversed: full attitude control (PX4's corner case)
            rw, rx, ry, rz = dw, dx, dy, dz
        else:
            # q_red = arc ⊗ q, a world-frame tilt applied to the current attitude
            rw, rx, ry, rz = (rw * qw - rx * qx - ry * qy - rz * qz,
                              rw * qx + rx * qw + ry * qz - rz * qy,
                              rw * qy - rx * qz + ry * qw + rz * qx,
                              rw * qz + rx * qy - ry * qx + rz * qw)
        # q_dyaw = q_red⁻¹ ⊗ q_d: (cos ψ/2, 0, 0, sin ψ/2) up to round-off
        yw = rw * dw + rx * dx + ry * dy + rz * dz
        yz = rw * dz - rx * dy + ry * dx - rz * dw
        if yw < 0.0 or (yw == 0.0 and yz < 0.0):
            yw, yz = -yw, -yz
        yw = 1.0 if yw > 1.0 else yw
        yz = 1.0 if yz > 1.0 else -1.0 if yz < -1.0 else yz
        w = self.yaw_weight
        sw = math.cos(w * math.acos(yw))
        sz = math.sin(w * math.asin(yz))
        # q_d ← q_red ⊗ (sw, 0, 0, sz)
        dw = rw * sw - rz * sz
        dx = rx * sw + ry * sz
        dy = ry * sw - rx * sz
        dz = rz * sw + rw * sz
        # q_e = q⁻¹ ⊗ q_d, e_q = 2 Im(canonical(q_e))
        ew = qw * dw + qx * dx + qy * dy + qz * dz
        ex = qw * dx - qx * dw - qy * dz + qz * dy
        ey = qw * dy + qx * dz - qy * dw - qz * dx
        ez = qw * dz - qx * dy + qy * dx - qz * dw
        if ew < 0.0 or (ew == 0.0 and (ex < 0.0 or (ex == 0.0 and (
                ey < 0.0 or (ey == 0.0 and ez < 0.0))))):
            ex, ey, ez = -ex, -ey, -ez
        ox = 2.0 * self.kx * ex + ff_B[0]
        oy = 2.0 * self.ky * ey + ff_B[1]
        oz = 2.0 * self.kz * ez + ff_B[2]
        lx, ly, lz = self.lx, self.ly, self.lz
        return (lx if ox > lx else -lx if ox < -lx else ox,
                ly if oy > ly else -ly if oy < -ly else oy,
                lz if oz > lz else -lz if oz < -lz else oz)


# -- filters ----------------------------------------------------------------------------------
def butterworth2_coefficients(sample_hz: float, cutoff_hz: float
                              ) -> tuple[float, float, float, float, float]:
    """(b0, b1, b2, a1, a2) of PX4's LowPassFilter2p: the bilinear 2nd-order Butterworth.

    Raises ValueError unless 0 < cutoff < sample / 2 (PX4 would silently pass the signal
    through; here the configuration is refused).
    """
    if not 0.0 < cutoff_hz < 0.5 * sample_hz:
        raise ValueError(
            f"Butterworth cutoff {cutoff_hz!r} Hz must be in (0, {0.5 * sample_hz:g}) Hz "
            f"(half the {sample_hz:g} Hz tick rate)"
        )
    ohm = math.tan(math.pi * cutoff_hz / sample_hz)
    c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
    b0 = ohm * ohm / c
    a1 = 2.0 * (ohm * ohm - 1.0) / c
    a2 = (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c
    return (b0, 2.0 * b0, b0, a1, a2)


# -- the rate PID ------------------------------------------------------------------------------
class Px4RatePid:
    """PX4's rate controller (module docstring), normalized torque out; stateful.

    gains : Px4Gains (rate_p, rate_i, rate_d, rate_ff, int_lim, dgyro_cutoff_hz,
    yaw_tq_cutoff_hz); dt_s : the tick [s].

    ``integral`` (normalized torque) and ``accel_f`` (the filtered ω̇ [rad/s²]) are exposed;
    ``sat_pos`` / ``sat_neg`` are the allocator's flags for the next integrator update;
    ``landed`` freezes the integrator (PX4 integrates only when not landed).
    """

    def __init__(self, gains: Px4Gains, dt_s: float) -> None:
        if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"tick dt_s = {dt_s!r} must be a finite number > 0")
        self.dt = float(dt_s)
        self.set_gains(gains)
        self.reset()

    def set_gains(self, g: Px4Gains) -> None:
        """New gains and filter cutoffs; the integrator and filter states are kept."""
        self.p, self.i, self.d, self.ff, self.lim = (g.rate_p, g.rate_i, g.rate_d, g.rate_ff,
                                                     g.int_lim)
        fs = 1.0 / self.dt
        self._bq = (butterworth2_coefficients(fs, g.dgyro_cutoff_hz)
                    if g.dgyro_cutoff_hz > 0.0 else None)
        if g.yaw_tq_cutoff_hz > 0.0:
            tau = 1.0 / (2.0 * math.pi * g.yaw_tq_cutoff_hz)
            self._yaw_alpha = self.dt / (self.dt + tau)  # PX4 AlphaFilter
        else:
            self._yaw_alpha = 1.0

    def reset(self) -> None:
        """Zero the integrator, the D-term filter, the yaw low-pass and the flags."""
        self.integral = [0.0, 0.0, 0.0]
        self._prev: Vec3 | None = None
        self._z1 = [0.0, 0.0, 0.0]
        self._z2 = [0.0, 0.0, 0.0]
        self._yaw_out = 0.0
        self.accel_f: Vec3 = (0.0, 0.0, 0.0)
        self.sat_pos = [False, False, False]
        self.sat_neg = [False, False, False]
        self.landed = False

    def set_saturation(self, positive: tuple[bool, bool, bool],
                       negative: tuple[bool, bool, bool]) -> None:
        """The allocator's saturation flags per axis (PX4 setSaturationStatus)."""
        self.sat_pos = [bool(v) for v in positive]
        self.sat_neg = [bool(v) for v in negative]

    def update(self, rate: Vec3, rate_sp: Vec3) -> Vec3:
        """Normalized torque for the measured body rate and the rate set point [rad/s]."""
        dt = self.dt
        prev = self._prev
        self._prev = rate
        if prev is None:
            raw = (0.0, 0.0, 0.0)
        else:
            inv = 1.0 / dt
            raw = ((rate[0] - prev[0]) * inv, (rate[1] - prev[1]) * inv,
                   (rate[2] - prev[2]) * inv)
        bq = self._bq
        if bq is None:
            acc = raw
        else:
            b0, b1, b2, a1, a2 = bq
            z1, z2 = self._z1, self._z2
            out = [0.0, 0.0, 0.0]
            for k in range(3):
                d0 = raw[k] - z1[k] * a1 - z2[k] * a2
                out[k] = d0 * b0 + z1[k] * b1 + z2[k] * b2
                z2[k] = z1[k]
                z1[k] = d0
            acc = (out[0], out[1], out[2])
        self.accel_f = acc
        p, i, d, ff, lim, integ = self.p, self.i, self.d, self.ff, self.lim, self.integral
        tau = [0.0, 0.0, 0.0]
        sat_pos, sat_neg = self.sat_pos, self.sat_neg
        landed = self.landed
        for k in range(3):
            e = rate_sp[k] - rate[k]
            tau[k] = p[k] * e + integ[k] - d[k] * acc[k] + ff[k] * rate_sp[k]
            if landed:
                continue
            # updateIntegral: no further growth into a saturated direction
            if sat_pos[k] and e > 0.0:
                e = 0.0
            if sat_neg[k] and e < 0.0:
                e = 0.0
            f = e / I_FACTOR_RATE_RAD_S
            f = 1.0 - f * f
            if f > 0.0:
                v = integ[k] + f * i[k] * e * dt
                if math.isfinite(v):  # PX4 keeps the last value on a non-finite result
                    lk = lim[k]
                    integ[k] = lk if v > lk else -lk if v < -lk else v
        a = self._yaw_alpha
        if a < 1.0:
            self._yaw_out += a * (tau[2] - self._yaw_out)
            tau[2] = self._yaw_out
        return (tau[0], tau[1], tau[2])


# -- the cascade as an AttitudeLaw --------------------------------------------------------------
class Px4Cascade:
    """PX4's attitude P + rate PID on the generator command; an ``AttitudeLaw``.

    design : the controller's model (T_max, c_m for the torque unit); geometry : rotor
    layout; dt_s : tick [s]; gains : Px4Gains (PX4's defaults).

    ``saturation_feedback(tau_requested, tau_allocated)`` takes the allocator's input torque
    and its saturated output (``AllocationResult.tau_N_m``) [N m] after each tick: an axis
    whose torque was cut is saturated in the sign of the cut (PX4's unallocated torque), and
    the next integrator update does not grow into it. ``set_landed(flag)`` freezes the
    integrators while on the ground.

    After ``torque``: ``rate_sp`` [rad/s] and ``tau_norm`` (normalized) of that tick.
    """

    name = "px4"

    def __init__(self, design: DesignParams, geometry: RotorGeometry, dt_s: float,
                 gains: Px4Gains | None = None) -> None:
        self._authority = torque_authority(design, geometry)
        self._px4_unit = px4_normalized_torque_unit(design, geometry)
        self.gains = gains if gains is not None else Px4Gains()
        self.rate = Px4RatePid(self.gains, dt_s)
        self.set_gains(self.gains)
        self.rate_sp: Vec3 = (0.0, 0.0, 0.0)
        self.tau_norm: Vec3 = (0.0, 0.0, 0.0)

    def set_gains(self, gains: Px4Gains) -> None:
        """Retune; the rate loop keeps its integrator and filter states (as PX4 does)."""
        self.gains = gains
        self.attitude = Px4AttitudeP(gains.att_p, gains.yaw_weight, gains.rate_max_rad_s)
        self.rate.set_gains(gains)
        self.torque_unit: Vec3 = (self._authority if gains.torque_norm == "authority"
                                  else self._px4_unit)

    def update_gains(self, get: Callable[[str], float]) -> None:
        """Re-read the PX4_* parameters from a parameter getter."""
        self.set_gains(px4_gains(get))

    def reset(self) -> None:
        self.rate.reset()
        self.rate_sp = (0.0, 0.0, 0.0)
        self.tau_norm = (0.0, 0.0, 0.0)

    def set_landed(self, landed: bool) -> None:
        """Freeze (True) or release the rate integrators, as PX4 does on its land detector."""
        self.rate.landed = bool(landed)

    def saturation_feedback(self, tau_requested: Vec3, tau_allocated: Vec3) -> None:
        """Per-axis saturation flags from the allocation of the last torque (see class doc)."""
        u = self.torque_unit
        pos = [False, False, False]
        neg = [False, False, False]
        for k in range(3):
            cut = (tau_requested[k] - tau_allocated[k]) / u[k]
            if cut > 1.1920929e-07:  # FLT_EPSILON on normalized torque, as PX4
                pos[k] = True
            elif cut < -1.1920929e-07:
                neg[k] = True
        self.rate.sat_pos = pos
        self.rate.sat_neg = neg

    def torque(self, q: Quat, omega_B: Vec3, q_c: Quat, omega_c_C: Vec3,
               omega_c_dot_C: Vec3) -> Vec3:
        """τ_b [N m, body FRD]; ω̇_c is unused (PX4 has no acceleration feed-forward)."""
        # feed-forward R_BC ᶜω_c with q_e = q̄_c ⊗ q (14)
        ff = command_in_body(q, q_c, omega_c_C, omega_c_dot_C)[4:7]
        sp = self.attitude.update(q, q_c, ff)
        tn = self.rate.update(omega_B, sp)
        self.rate_sp = sp
        self.tau_norm = tn
        u = self.torque_unit
        return (tn[0] * u[0], tn[1] * u[1], tn[2] * u[2])

"""State estimation: a quaternion complementary filter with gyro-bias estimation (Mahony,
Hamel, Pflimlin, IEEE TAC 53(5) 2008, eq. 48; the structure of PX4's attitude_estimator_q),
aided by GPS velocity when HIL_GPS flows, and a baro + accelerometer height filter.
(The ground-truth option, HIL_STATE_QUATERNION, is in the flight core.)

Propagation, every tick of Δt: q̂ ← q̂ ⊗ exp_v((ω̄_y − b̂ + c) Δt/2), normalized, with ω̄_y the
mean of the last two gyro samples (second order over the tick) and c the correction rate;
b̂ ← clip(b̂ − k_I c Δt, ±b_max). The rate given to the controller is ω̂ = ω_y − b̂ (PX4).

Tilt information. A multirotor's accelerometer measures the specific force, which in flight
is the thrust (along −b_z) plus drag: without drag it says "level" whatever the attitude, so
a Mahony filter on the accelerometer alone is only right at rest or in unaccelerated flight,
and integrates any accelerometer bias into the gyro bias. Two sources, per tick:

* GPS velocity (when a fix is younger than GPS_STALE_US, ``vel_w_rad_s`` > 0): a velocity
  state v̂_N is propagated with R̂ f_B + g e3; at each fix the innovation ν = v_gps − v̂
  corrects v̂ (K_v = 3ω T), rotates q̂ about the NED axes by φ_N = 3ω² T (ν_E, −ν_N, 0)/g
  (spread evenly over the next GPS period T: a jump at 10 Hz would be noise the controller
  sees) and the bias by −(ω/3) R̂ᵀ φ_N, since a tilt error δθ makes v̂ drift by
  g (δθ_E, −δθ_N): tilt, velocity error and bias have a triple pole at ω (velocity-aided
  attitude estimation);
* else the accelerometer (classic Mahony): c = k_P (v_a × v̂), v_a = −f_B/‖f_B‖ the measured
  "down", v̂ = R̂ᵀ e3; skipped (gated) when | ‖f_B‖ − g | > acc_gate·g (high-g flight) or,
  with ``tilt_gate_rad`` > 0, while the estimated tilt is larger.

Heading: the magnetometer, yaw only (c += −k_mag e_ψ R̂ᵀ e3, e_ψ the heading of R̂ m_B minus
the declination), so magnetic errors never tilt the estimate; the first sample aligns the
heading directly, then for FAST_HEADING_S the gain is 10 times higher (one sample carries
~1° of noise), without feeding the gyro bias.

Height (positive up, above the ground at ``ground_alt_m`` AMSL) and vertical speed: a
third-order complementary filter, accelerometer (rotated to NED, gravity removed) integrated
and corrected at each baro sample with the gains of a triple pole at ``height_w_rad_s``
(h += 3ω Δt_b ν, v += 3ω² Δt_b ν, b_a −= ω³ Δt_b ν), the baro altitude from the static
pressure by the ISA formula PX4 uses.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from controller.law.quat import from_euler_zyx
from hil_bridge.records import FIELDS_ACCEL, FIELDS_MAG, FIELDS_RESET

FIELDS_ABS_PRESSURE = 1 << 9  # the abs_pressure bit of the BARO group

GPS_STALE_US = 500_000  # a GPS fix older than this no longer aids the tilt
FAST_HEADING_S = 0.5  # after the first heading: magnetometer gain ×(1 + FAST_HEADING_GAIN)
FAST_HEADING_GAIN = 9.0
MAX_GAP_TICKS = 20  # a longer gap between samples is integrated as one tick

# ISA (as PX4): h = T1/a ((p/p1)^(−aR/g) − 1)
_ISA_P1_HPA = 1013.25
_ISA_EXP = 0.0065 * 287.05 / 9.80665
_ISA_SCALE = 288.15 / 0.0065


def baro_altitude_m(abs_pressure_hPa: float) -> float:
    """Pressure altitude AMSL [m] of a static pressure [hPa] (ISA troposphere, as PX4)."""
    if not abs_pressure_hPa > 0.0:
        raise ValueError(f"static pressure {abs_pressure_hPa!r} hPa must be > 0")
    return _ISA_SCALE * (1.0 - (abs_pressure_hPa / _ISA_P1_HPA) ** _ISA_EXP)


class EstimatorGains(NamedTuple):
    """Gains of the complementary filter (parameter names EST_*).

    k_p [rad/s] accelerometer correction, k_i [1/s] gyro bias (accelerometer and heading),
    k_mag [rad/s] heading, bias_max [rad/s], acc_gate [g], tilt_gate_rad (0 = off),
    vel_w_rad_s GPS-velocity aiding bandwidth (0 = off), mag_decl_rad, height_w_rad_s
    (height filter crossover), ground_alt_m (AMSL altitude of the ground: height reference).
    """

    k_p: float = 2.0
    k_i: float = 0.3
    k_mag: float = 1.0
    bias_max: float = 0.1
    acc_gate: float = 0.15
    tilt_gate_rad: float = 0.07
    vel_w_rad_s: float = 0.8
    mag_decl_rad: float = 0.05945
    height_w_rad_s: float = 1.0
    ground_alt_m: float = 488.0


class ComplementaryFilter:
    """Attitude, bias-corrected rates, height and vertical speed from HIL_SENSOR samples.

    gains : EstimatorGains; gravity_m_s2 : g; dt_s : tick.
    ``gps(frame)`` hands over the latest HIL_GPS fix (repeats are ignored); ``update(sensor)``
    runs one tick. After it: ``q`` (q_NB), ``omega`` (body FRD, rad/s), ``bias`` (rad/s),
    ``height_m`` and ``vz_up_m_s`` (None until the first baro sample), ``mode`` ("gps",
    "accel" or "gyro": the tilt source of the tick).
    """

    def __init__(self, gains: EstimatorGains, gravity_m_s2: float, dt_s: float) -> None:
        if not dt_s > 0.0:
            raise ValueError(f"tick dt_s = {dt_s!r} must be > 0")
        self.gains = gains
        self.g = gravity_m_s2
        self.dt = dt_s
        self._max_gap_us = round(MAX_GAP_TICKS * dt_s * 1e6)
        self.reset()

    def reset(self) -> None:
        self.ready = False
        self.q: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
        self.omega: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.bias = [0.0, 0.0, 0.0]
        self.height_m: float | None = None
        self.vz_up_m_s: float | None = None
        self.v_N: list[float] | None = None  # velocity state of the GPS aiding
        self.mode = "gyro"
        self._t_prev_us = 0
        self._acc_bias_up = 0.0
        self._baro_t_us = 0
        self._gyro_prev: tuple[float, float, float] | None = None
        self._mag_err = 0.0  # heading error of the last magnetometer sample [rad]
        self._yaw_from_mag = False
        self._fast_heading_ticks = 0  # ticks left of the fast initial heading convergence
        self._gps_t_us: int | None = None
        self._gps_pending = None
        self._tilt_rate_N = (0.0, 0.0)  # GPS tilt correction being applied [rad/s, NED]
        self._tilt_rate_ticks = 0

    def set_gains(self, gains: EstimatorGains) -> None:
        self.gains = gains

    def gps(self, fix) -> None:
        """The latest ``GpsFrame`` (its velocity is used at the next ``update``)."""
        if fix is not None and fix.t_us != self._gps_t_us:
            self._gps_pending = fix

    # -- initial alignment ---------------------------------------------------------------
    def _align(self, accel: tuple[float, float, float], mag: tuple[float, float, float] | None
               ) -> None:
        ax, ay, az = accel
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if n < 0.5 * self.g:
            return  # no usable gravity (free fall): wait for the next sample
        dx, dy, dz = -ax / n, -ay / n, -az / n  # gravity direction in body = R_NBᵀ e3
        roll = math.atan2(dy, dz)
        pitch = math.atan2(-dx, math.sqrt(dy * dy + dz * dz))
        yaw = 0.0
        if mag is not None and any(mag):
            yaw = self._mag_yaw(roll, pitch, mag)
            self._yaw_from_mag = True
            self._fast_heading_ticks = round(FAST_HEADING_S / self.dt)
        self.q = from_euler_zyx(roll, pitch, yaw)
        self.ready = True

    def _mag_yaw(self, roll: float, pitch: float, mag: tuple[float, float, float]) -> float:
        """Heading ψ = decl − atan2(m_h,y, m_h,x) with m_h the field de-tilted by roll/pitch."""
        mx, my, mz = mag
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        # R_y(θ) R_x(φ) m
        hx = cp * mx + sp * sr * my + sp * cr * mz
        hy = cr * my - sr * mz
        return _wrap(self.gains.mag_decl_rad - math.atan2(hy, hx))

    # -- per tick ------------------------------------------------------------------------
    def update(self, sensor) -> None:
        """One tick with a ``SensorFrame``."""
        fields = sensor.fields_updated
        accel = sensor.accel_B_m_s2
        mag = sensor.mag_B_gauss if fields & FIELDS_MAG else None
        if fields & FIELDS_RESET:
            self.reset()
        t_us = sensor.t_us
        if not self.ready:
            if fields & FIELDS_ACCEL:
                self._align(accel, mag)
            self._gyro_prev = sensor.gyro_B_rad_s
            self._t_prev_us = t_us
            if not self.ready:
                return
        gn = self.gains
        # the time since the last sample: one tick, or more if a frame was skipped (a
        # real-time link that dropped one); never more than MAX_GAP_TICKS ticks
        gap = t_us - self._t_prev_us
        self._t_prev_us = t_us
        if gap == 0:
            dt = 0.0  # the frame the filter aligned on: nothing to propagate yet
        else:
            dt = gap * 1e-6 if 0 < gap <= self._max_gap_us else self.dt
        g = self.g
        qw, qx, qy, qz = self.q
        ax, ay, az = accel
        gps_mode = (gn.vel_w_rad_s > 0.0 and self._gps_t_us is not None
                    and t_us - self._gps_t_us < GPS_STALE_US)
        cx = cy = cz = 0.0
        if gps_mode:
            self.mode = "gps"
            if self._tilt_rate_ticks > 0:
                self._tilt_rate_ticks -= 1
                rx, ry = self._tilt_rate_N
                # body components of the NED rate (rx, ry, 0): R̂ᵀ r
                tx = 2.0 * (-qz * ry)
                ty = 2.0 * (qz * rx)
                tz = 2.0 * (qx * ry - qy * rx)
                fx_ = rx - qw * tx + (qy * tz - qz * ty)
                fy_ = ry - qw * ty + (qz * tx - qx * tz)
                fz_ = 0.0 - qw * tz + (qx * ty - qy * tx)
                gc = (fx_, fy_, fz_)
            else:
                gc = (0.0, 0.0, 0.0)
        elif fields & FIELDS_ACCEL and gn.k_p > 0.0:
            # accelerometer: measured vs predicted "down", both in body
            an = math.sqrt(ax * ax + ay * ay + az * az)
            ok = an > 0.0 and abs(an - g) <= gn.acc_gate * g
            if ok and gn.tilt_gate_rad > 0.0:
                ok = 1.0 - 2.0 * (qx * qx + qy * qy) >= math.cos(gn.tilt_gate_rad)
            if ok:
                vax, vay, vaz = -ax / an, -ay / an, -az / an
                # v̂ = R̂ᵀ e3, the third row of R̂
                vhx = 2.0 * (qx * qz - qw * qy)
                vhy = 2.0 * (qy * qz + qw * qx)
                vhz = 1.0 - 2.0 * (qx * qx + qy * qy)
                kp = gn.k_p
                cx = kp * (vay * vhz - vaz * vhy)
                cy = kp * (vaz * vhx - vax * vhz)
                cz = kp * (vax * vhy - vay * vhx)
                self.mode = "accel"
            else:
                self.mode = "gyro"
        else:
            self.mode = "gyro"
        # magnetometer: heading only, about the NED z axis
        if mag is not None:
            self._magnetometer(mag)
        fx = fy = fz = 0.0
        if self._yaw_from_mag and gn.k_mag > 0.0:
            k = -gn.k_mag * self._mag_err
            mx_ = k * 2.0 * (qx * qz - qw * qy)
            my_ = k * 2.0 * (qy * qz + qw * qx)
            mz_ = k * (1.0 - 2.0 * (qx * qx + qy * qy))
            cx += mx_
            cy += my_
            cz += mz_
            if self._fast_heading_ticks > 0:
                # the first heading came from one noisy sample: converge faster for
                # FAST_HEADING_S, without feeding the gyro bias with it
                self._fast_heading_ticks -= 1
                fx, fy, fz = FAST_HEADING_GAIN * mx_, FAST_HEADING_GAIN * my_, \
                    FAST_HEADING_GAIN * mz_
        b = self.bias
        if gn.k_i > 0.0 and (cx or cy or cz):
            ki = gn.k_i * dt
            bmax = gn.bias_max
            v = b[0] - ki * cx
            b[0] = -bmax if v < -bmax else bmax if v > bmax else v
            v = b[1] - ki * cy
            b[1] = -bmax if v < -bmax else bmax if v > bmax else v
            v = b[2] - ki * cz
            b[2] = -bmax if v < -bmax else bmax if v > bmax else v
        cx += fx
        cy += fy
        cz += fz
        if gps_mode:  # the GPS tilt correction gc of this tick (above)
            cx += gc[0]
            cy += gc[1]
            cz += gc[2]
        gx, gy, gz = sensor.gyro_B_rad_s
        px, py, pz = self._gyro_prev if self._gyro_prev is not None else (gx, gy, gz)
        self._gyro_prev = (gx, gy, gz)
        self.omega = (gx - b[0], gy - b[1], gz - b[2])
        # q ⊗ exp_v((ω̄ − b + c) Δt / 2)
        h = 0.5 * dt
        vx = (0.5 * (gx + px) - b[0] + cx) * h
        vy = (0.5 * (gy + py) - b[1] + cy) * h
        vz = (0.5 * (gz + pz) - b[2] + cz) * h
        a2 = vx * vx + vy * vy + vz * vz
        if a2 < 1e-12:
            c = 1.0 - 0.5 * a2
            f = 1.0 - a2 / 6.0
        else:
            a = math.sqrt(a2)
            c = math.cos(a)
            f = math.sin(a) / a
        vx, vy, vz = f * vx, f * vy, f * vz
        nw = qw * c - qx * vx - qy * vy - qz * vz
        nx = qw * vx + qx * c + qy * vz - qz * vy
        ny = qw * vy - qx * vz + qy * c + qz * vx
        nz = qw * vz + qx * vy - qy * vx + qz * c
        n = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        if nw < 0.0:
            n = -n
        qw, qx, qy, qz = nw * n, nx * n, ny * n, nz * n
        self.q = (qw, qx, qy, qz)
        # specific force in NED: R̂ f_B
        tx = 2.0 * (qy * az - qz * ay)
        ty = 2.0 * (qz * ax - qx * az)
        tz = 2.0 * (qx * ay - qy * ax)
        fnx = ax + qw * tx + (qy * tz - qz * ty)
        fny = ay + qw * ty + (qz * tx - qx * tz)
        fnz = az + qw * tz + (qx * ty - qy * tx)
        vel = self.v_N
        if vel is not None:
            vel[0] += dt * fnx
            vel[1] += dt * fny
            vel[2] += dt * (fnz + g)
        if self._gps_pending is not None:
            self._gps_epoch(self._gps_pending)
            self._gps_pending = None
        self._height(sensor, fields, -(fnz + g), dt)

    def _gps_epoch(self, fix) -> None:
        """Velocity aiding at one GPS fix (see the module docstring)."""
        v = fix.vel_N_m_s
        last = self._gps_t_us
        self._gps_t_us = fix.t_us
        vel = self.v_N
        w = self.gains.vel_w_rad_s
        if vel is None or last is None or not w > 0.0:
            self.v_N = [float(v[0]), float(v[1]), float(v[2])]
            return
        period = (fix.t_us - last) * 1e-6
        if not 0.0 < period < GPS_STALE_US * 1e-6:
            self.v_N = [float(v[0]), float(v[1]), float(v[2])]  # a gap: restart the aiding
            return
        nu_n, nu_e, nu_d = v[0] - vel[0], v[1] - vel[1], v[2] - vel[2]
        kv = min(1.0, 3.0 * w * period)
        vel[0] += kv * nu_n
        vel[1] += kv * nu_e
        vel[2] += kv * nu_d
        kt = 3.0 * w * w * period / self.g
        pnx, pny = kt * nu_e, -kt * nu_n  # rotation of the estimate, NED axes [rad]
        # applied as a rate over the next GPS period (a jump at 10 Hz would be noise the
        # controller sees), the gyro bias at once: −(ω/3) R̂ᵀ φ_N
        self._tilt_rate_N = (pnx / period, pny / period)
        self._tilt_rate_ticks = max(1, round(period / self.dt))
        qw, qx, qy, qz = self.q
        tx = 2.0 * (-qz * pny)
        ty = 2.0 * (qz * pnx)
        tz = 2.0 * (qx * pny - qy * pnx)
        bx = pnx - qw * tx + (qy * tz - qz * ty)
        by = pny - qw * ty + (qz * tx - qx * tz)
        bz = 0.0 - qw * tz + (qx * ty - qy * tx)
        kb = w / 3.0
        bmax = self.gains.bias_max
        b = self.bias
        for i, d in enumerate((bx, by, bz)):
            x = b[i] - kb * d
            b[i] = -bmax if x < -bmax else bmax if x > bmax else x

    def _magnetometer(self, mag: tuple[float, float, float]) -> None:
        mx, my, mz = mag
        if not (mx or my or mz):
            return
        qw, qx, qy, qz = self.q
        # m_N = R̂ m_B (x, y components)
        tx = 2.0 * (qy * mz - qz * my)
        ty = 2.0 * (qz * mx - qx * mz)
        tz = 2.0 * (qx * my - qy * mx)
        hx = mx + qw * tx + (qy * tz - qz * ty)
        hy = my + qw * ty + (qz * tx - qx * tz)
        err = _wrap(math.atan2(hy, hx) - self.gains.mag_decl_rad)
        if not self._yaw_from_mag:
            # first heading: rotate the estimate about NED z onto the magnetic heading
            c, s = math.cos(-0.5 * err), math.sin(-0.5 * err)
            self.q = (c * qw - s * qz, c * qx - s * qy, c * qy + s * qx, c * qz + s * qw)
            self._yaw_from_mag = True
            self._mag_err = 0.0
            self._fast_heading_ticks = round(FAST_HEADING_S / self.dt)
            return
        self._mag_err = err

    def _height(self, sensor, fields: int, a_up: float, dt: float) -> None:
        h = self.height_m
        if h is not None:
            v = self.vz_up_m_s
            a = a_up - self._acc_bias_up
            h += dt * v + 0.5 * dt * dt * a
            v += dt * a
            self.height_m, self.vz_up_m_s = h, v
        if fields & FIELDS_ABS_PRESSURE and sensor.abs_pressure_hPa > 0.0:
            hb = baro_altitude_m(sensor.abs_pressure_hPa) - self.gains.ground_alt_m
            if h is None:
                self.height_m, self.vz_up_m_s = hb, 0.0
                self._baro_t_us = sensor.t_us
                return
            dtb = (sensor.t_us - self._baro_t_us) * 1e-6
            self._baro_t_us = sensor.t_us
            if dtb <= 0.0:
                return
            w = self.gains.height_w_rad_s
            nu = hb - self.height_m
            self.height_m += min(1.0, 3.0 * w * dtb) * nu
            self.vz_up_m_s += 3.0 * w * w * dtb * nu
            self._acc_bias_up -= w * w * w * dtb * nu


def _wrap(a: float) -> float:
    """Angle wrapped to (−π, π]."""
    return math.atan2(math.sin(a), math.cos(a))

"""The flight core: one tick of the paper's controller (Fig. 2) and the vehicle's state machine.

    HIL_SENSOR -> estimator -> sequencer (q_r, h_sp) -> trajectory generator (20)
               -> baseline law (24) -> MRAC (32) -> height hold -> allocation (13), (22)
               -> ESC map -> HIL_ACTUATOR_CONTROLS ; PCH motor model (37) -> MRAC (35), (36)

Pure: no I/O, no clock; the vehicle process (``controller.vehicle.process``) feeds it sensor frames
and ships its actuator frames. Time is the tick time of the sensor frames (architecture §2):
the flight starts on the first tick flown armed; mission time is ``t_us − t_start_us``.

Arming is accepted before any sensor data: the vehicle then flies from its first sensor frame.
On the first armed tick the generator starts at the current estimate (level reference with the
current heading), the height set point at the current height, the adaptive estimates at their
design values, the integrators at zero: so arming mid-run (MAVSDK) and a ``start = "hover"``
flight both start cleanly. Disarmed: all-zero controls and ``mode`` without bit 128.

With ``estimator = "truth"`` the attitude, rates and height are HIL_STATE_QUATERNION's
(propagated over the ticks since its sample); when it is older than TRUTH_STALE_US the
complementary filter, which always runs, stands in (counted in ``truth_stale_ticks``).

``FlightCore`` implements ``controller.core.vehicle_api.VehicleControl`` for the ground link. Its
records in and out are the HIL link's typed records (``hil_bridge.records``: pure data, the one
module of the bridge that pure modules may import, tests/test_layering.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from controller.core.gains import (
    LAW_FACTORIES,
    attitude_switch,
    estimator_gains,
    height_gains,
    mrac_gains,
    retuned_switch,
)
from controller.core.parameters import make_param_table
from controller.core.setup import SetupError, VehicleSetup
from controller.core.vehicle_api import (
    MODE_MISSION,
    MODE_OFFBOARD,
    MODE_STABILIZED,
    BatteryReading,
    CoreCounters,
    FlightMode,
    OffboardSetpoint,
)
from controller.core.vehicle_commands import VehicleCommands
from controller.core.vehicle_log import IDLE_MIDDLE
from controller.law import quat
from controller.law.allocation import SAT_THRUST, Allocator, EscMap
from controller.law.baseline import AttitudeLaw, PaperBaseline
from controller.law.estimator import ComplementaryFilter
from controller.law.events import AdaptationSwitch
from controller.law.hedging import MotorModel
from controller.law.height import HeightHold
from controller.law.mrac import Mrac
from controller.law.params import rotor_geometry
from controller.law.sequencer import Sequencer
from controller.law.trajectory import TrajectoryGenerator
from hil_bridge.records import (
    ACTUATOR_FLAG_LOCKSTEP,
    FIELDS_RESET,
    MODE_FLAG_CUSTOM_MODE_ENABLED,
    MODE_FLAG_SAFETY_ARMED,
    N_CONTROLS,
    ActuatorFrame,
    new_actuator_frame,
)

_ZEROS16 = (0.0,) * N_CONTROLS
_ZEROS12 = (0.0,) * (N_CONTROLS - 4)  # the unused channels after the four motors

AIRBORNE_HEIGHT_M = 0.25  # above this at arming the design rotor model starts at hover trim
TRUTH_STALE_US = 20_000  # older ground truth: the complementary filter stands in


class FlightCore(VehicleCommands):
    """The vehicle's 1 kHz loop (see the module docstring).

    setup : VehicleSetup; augment : False builds the paper's law without MRAC (the reference
    for "adaptation off equals the baseline").
    """

    def __init__(self, setup: VehicleSetup, *, augment: bool = True) -> None:
        if setup.law not in LAW_FACTORIES:
            raise SetupError(
                f"control law {setup.law!r} is not available in this build (available: "
                f"{', '.join(sorted(LAW_FACTORIES))})"
            )
        self.setup = setup
        self.design = d = setup.design
        self.params = make_param_table()
        self.params.update(setup.param_overrides, source="VehicleSetup.param_overrides")
        self._params_version = self.params.version
        self.dt_us = setup.dt_us
        self.dt = self.dt_us * 1e-6
        self.geometry = rotor_geometry(setup.geometry, d.arm_length_m)
        self.alloc = Allocator.from_design(d, self.geometry)
        self.esc = EscMap(d)
        self.motors = MotorModel(d, self.alloc, self.dt)
        self._augment = augment and setup.law == "paper"
        self._truth_estimator = setup.estimator == "truth"
        p = self.params.get
        self.estimator = ComplementaryFilter(estimator_gains(p), d.gravity_m_s2, self.dt)
        self.sequencer = Sequencer()
        self.sequencer.load(setup.events)
        self.generator = TrajectoryGenerator(p("ATT_W0"), p("ATT_D"), self.dt, attitude_switch(p))
        self._bind_law(LAW_FACTORIES[setup.law](self))
        self.mrac = Mrac(d, mrac_gains(p), self.dt) if self._augment else None
        self.height = HeightHold(d.mass_kg, d.gravity_m_s2, height_gains(p), self.dt)
        self._hover_f = d.weight_N / 4.0
        self._f_total_max = 4.0 * d.thrust_max_N
        self._theta_D = d.theta_D  # the log's stand-ins without MRAC (computed once)
        self._lambda_D = d.lambda_D
        self._gnd_alt = p("EST_GND_ALT")  # the truth height's reference
        # state
        self.armed = False
        self.mode: FlightMode = MODE_MISSION if setup.events else MODE_STABILIZED
        self.adaptive = bool(p("ADAPTIVE")) and self._augment
        self._adaptive_was = False
        self._tg_hedge = bool(p("ATT_TG_HEDGE"))
        self._pch = bool(p("MRAC_PCH"))
        self.t_us = 0
        self.t_start_us: int | None = None
        self._flying = False  # armed and initialised on a tick
        self._have_sensor = False
        self.last_sensor = None
        self.last_truth = None
        self.last_gps = None
        self.battery: BatteryReading | None = None
        self._offboard: OffboardSetpoint | None = None
        self._q_r: quat.Quat = quat.IDENTITY
        self._ref_version = -1
        self._h_sp: float | None = None
        self._tau_star: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._hedge_B: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._thrust_clip = 0
        self._thrust_star = 0.0
        self.counters = CoreCounters()
        self.gain_error = ""
        self._log = self._idle_row(0)

    # -- parameters ----------------------------------------------------------------------
    def _bind_law(self, law: AttitudeLaw) -> None:
        """Fly ``law``, with its optional hooks (PX4: saturation feedback, land detector)."""
        self.law = law
        self._sat_feedback = getattr(law, "saturation_feedback", None)
        self._set_landed = getattr(law, "set_landed", None)

    def params_changed(self) -> None:
        """Rebuild the gains from the table (state kept: estimates, integrators, filters)."""
        self._params_version = self.params.version
        p = self.params.get
        self.estimator.set_gains(estimator_gains(p))
        self._gnd_alt = p("EST_GND_ALT")
        gen = self.generator
        gen.set_gains(p("ATT_W0"), p("ATT_D"))
        gen.switch = retuned_switch(p, gen.switch)
        law = self.law
        if isinstance(law, PaperBaseline):
            law.k_q, law.k_w = p("ATT_KQ"), p("ATT_KW")
            law.switch = retuned_switch(p, law.switch)
        elif hasattr(law, "update_gains"):
            try:
                law.update_gains(p)  # retune in flight, integrators kept
            except ValueError as exc:  # e.g. a filter cutoff above half the tick rate
                self.counters.refused_gains += 1
                self.gain_error = str(exc)  # the law keeps flying its previous gains
        else:
            self._bind_law(LAW_FACTORIES[self.setup.law](self))
        if self.mrac is not None:
            self.mrac.set_gains(mrac_gains(p))
        self.height.gains = height_gains(p)
        self._tg_hedge = bool(p("ATT_TG_HEDGE"))
        self._pch = bool(p("MRAC_PCH"))
        self.adaptive = bool(p("ADAPTIVE")) and self._augment

    # -- the tick ------------------------------------------------------------------------
    _q_est: quat.Quat = quat.IDENTITY
    _w_est: quat.Vec3 = (0.0, 0.0, 0.0)
    _h_est: float | None = None
    _vz_est = 0.0
    _est_ok = False
    _cmd_last: tuple = (quat.IDENTITY, (0.0, 0.0, 0.0), quat.IDENTITY)  # q_c, ω_c, q

    def tick(self, sensor, truth=None, gps=None, log: Callable[[tuple], object] | None = None):
        """The vehicle's tick, the one body the vehicle process, the in-memory runner and the
        test harness fly: the latest ``GpsFrame`` (None: none yet), ``step``, then ``log`` (a
        ``TickLog.append`` or ``list.append``) gets the tick's row of VEHICLE_LOG_COLUMNS.
        Returns the actuator frame that answers ``sensor``."""
        if gps is not None:
            self.set_gps(gps)
        act = self.step(sensor, truth)
        if log is not None:
            log(self._log)
        return act

    def step(self, sensor, truth=None):
        """One tick: a ``SensorFrame`` (and the latest ``GroundTruthFrame`` or None) in, the
        actuator frame that answers it out."""
        t = sensor.t_us
        if self._have_sensor and t <= self.t_us and not sensor.fields_updated & FIELDS_RESET:
            self.counters.non_increasing_time += 1
            raise ValueError(
                f"sensor frame at {t} µs does not follow the last one at {self.t_us} µs "
                "(each tick once, in time order)"
            )
        if self.params.version != self._params_version:
            self.params_changed()
        self.t_us = t
        self._have_sensor = True
        self.last_sensor = sensor
        self.counters.ticks += 1
        self._estimate(sensor, truth)
        if not self.armed or not self._est_ok:
            self._log = self._idle_row(t)
            mode = MODE_FLAG_CUSTOM_MODE_ENABLED
            return ActuatorFrame(t, _ZEROS16, mode, ACTUATOR_FLAG_LOCKSTEP)
        if not self._flying:
            self._start_flight(t)
        return self._fly(t)

    def _estimate(self, sensor, truth) -> None:
        a = sensor.accel_B_m_s2
        w = sensor.gyro_B_rad_s
        if not math.isfinite(a[0] + a[1] + a[2] + w[0] + w[1] + w[2]):
            self.counters.bad_sensor_frames += 1
        else:
            self.estimator.update(sensor)
        est = self.estimator
        if self._truth_estimator:
            if truth is not None:
                self.last_truth = truth
            tr = self.last_truth
            if tr is not None and 0 <= sensor.t_us - tr.t_us <= TRUTH_STALE_US:
                q = tr.q_NB
                w = tr.omega_B_rad_s
                lag = (sensor.t_us - tr.t_us) * 1e-6
                if lag > 0.0:
                    q = quat.integrate(q, w, lag)
                self._q_est = quat.positive(q)
                self._w_est = w
                self._h_est = tr.alt_m - self._gnd_alt
                self._vz_est = -tr.vel_N_m_s[2]
                self._est_ok = True
                return
            self.counters.truth_stale_ticks += 1
        self._est_ok = est.ready
        self._q_est = est.q
        self._w_est = est.omega
        self._h_est = est.height_m
        self._vz_est = est.vz_up_m_s if est.vz_up_m_s is not None else 0.0

    def _start_flight(self, t: int) -> None:
        """First armed tick: everything starts from the current estimate (see module doc)."""
        self.t_start_us = t
        self._flying = True
        q = self._q_est
        yaw = quat.to_euler_zyx(q)[2]
        h = self._h_est
        self.sequencer.hold(0.0, 0.0, yaw, h)
        self._ref_version = -1
        self.generator.reset(q)
        self.law.reset()
        if self.mrac is not None:
            self.mrac.reset(self._w_est)
        self.height.reset()
        self._adaptive_was = False
        self._tau_star = (0.0, 0.0, 0.0)
        self._hedge_B = (0.0, 0.0, 0.0)
        self._thrust_clip = 0
        self._thrust_star = 0.0
        if h is not None and h > AIRBORNE_HEIGHT_M:
            self.motors.reset_to_thrust((self._hover_f,) * 4)
        else:
            w0 = self.design.esc_offset_rad_s
            self.motors.reset_to_speed((w0, w0, w0, w0))

    def _reference(self, mission_t: int) -> quat.Quat:
        seq = self.sequencer
        if self.mode == MODE_MISSION:
            for ev in seq.step(mission_t):
                if isinstance(ev, AdaptationSwitch):
                    self.set_adaptation(ev.enabled)
        if seq.version != self._ref_version:
            self._ref_version = seq.version
            self._q_r = quat.from_euler_zyx(seq.roll_ref_rad, seq.pitch_rad, seq.yaw_rad)
        return self._q_r

    def _fly(self, t: int):
        dt = self.dt
        mission_t = t - self.t_start_us
        q = self._q_est
        w = self._w_est
        q_r = self._reference(mission_t)
        gen = self.generator
        offboard = None
        if self.mode == MODE_OFFBOARD:
            # set-point loss is the ground link's business (wall clock: it switches to HOLD)
            offboard = self._offboard
            if offboard is not None and offboard.q_NB_sp is not None:
                q_r = quat.normalize(offboard.q_NB_sp)
        # hedge ν_h of the generator (previous tick's unachieved acceleration), C components
        if self._tg_hedge:
            hb = self._hedge_B
            qe = quat.mul(quat.conj(gen.q_c), q)
            hedge_C = quat.rotate(qe, hb)
        else:
            hedge_C = (0.0, 0.0, 0.0)
        if offboard is not None and offboard.q_NB_sp is None:
            # body-rate set point: the command integrates the rates, no generator dynamics
            wr = offboard.omega_B_sp_rad_s
            q_c = gen.q_c
            gen.q_c = quat.integrate(q_c, wr, dt)
            gen.omega_c = wr
            cmd_q, cmd_w, cmd_wd = q_c, wr, (0.0, 0.0, 0.0)
        else:
            cmd_q, cmd_w, cmd_wd = gen.step(q_r, hedge_C)
        if self._set_landed is not None:  # PX4: no integration while on the ground
            self._set_landed(self._h_est is not None and self._h_est < 0.1)
        tau_b = self.law.torque(q, w, cmd_q, cmd_w, cmd_wd)
        # MRAC (32)
        mr = self.mrac
        adaptive = self.adaptive
        if mr is not None and adaptive:
            if not self._adaptive_was:
                mr.idle(w, self._tau_star)
            mr.observe(w)
            tau_c = mr.control(tau_b)
        else:
            tau_c = tau_b
        self._adaptive_was = adaptive
        # collective thrust
        if offboard is not None:
            thrust = offboard.thrust * self._f_total_max
        else:
            h = self._h_est
            if h is None:
                thrust = self.design.weight_N / max(quat.tilt_cos(q), 0.5)
            else:
                if self.sequencer.height_sp_m is None:
                    self.sequencer.height_sp_m = h
                self.height.observe(-self.last_sensor.accel_B_m_s2[2], self._thrust_star)
                tilt_cos = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])  # quat.tilt_cos
                thrust = self.height.thrust(self.sequencer.height_sp_m, h, self._vz_est,
                                            tilt_cos, self._thrust_clip)
        # allocation (13), (22), ESC map
        res = self.alloc.allocate(tau_c[0], tau_c[1], tau_c[2], thrust)
        if self._sat_feedback is not None:  # PX4's integrator anti-windup
            self._sat_feedback(tau_c, res.tau_N_m)
        if res.saturation & SAT_THRUST:
            self._thrust_clip = 1 if thrust > res.thrust_total_N else -1
        else:
            self._thrust_clip = 0
        omega_tar = self.esc.rotor_speed(res.thrust_N)
        u = self.esc.command(omega_tar)
        # PCH (37): achieved control through the design motor model
        ach = self.motors.step(omega_tar)
        tau_star = (ach[0], ach[1], ach[2]) if self._pch else res.tau_N_m
        self._tau_star = tau_star
        self._thrust_star = ach[3]
        if mr is not None:
            if adaptive:
                mr.predict(tau_star)
            else:
                mr.idle(w, tau_star)
        if self._tg_hedge:
            lam = mr.lambda_hat if mr is not None and adaptive else self._lambda_D
            self._hedge_B = (lam[0] * (tau_c[0] - ach[0]), lam[1] * (tau_c[1] - ach[1]),
                             lam[2] * (tau_c[2] - ach[2]))
        self._cmd_last = (cmd_q, cmd_w, q)  # the body-frame command rate, when asked for
        self._log = self._row(t, mission_t, cmd_q, cmd_w, q_r, u, tau_b, tau_c, res, ach)
        controls = u + _ZEROS12
        mode = MODE_FLAG_CUSTOM_MODE_ENABLED | MODE_FLAG_SAFETY_ARMED
        return new_actuator_frame((t, controls, mode, ACTUATOR_FLAG_LOCKSTEP))

    # -- logs ----------------------------------------------------------------------------
    def _row(self, t, mission_t, cmd_q, cmd_w, q_r, u, tau_b, tau_c, res, ach) -> tuple:
        mr = self.mrac
        if mr is not None:
            th, lam, td, e = mr.theta_hat, mr.lambda_hat, mr.tau_d_hat, mr.e
        else:
            th, lam, td, e = self._theta_D, self._lambda_D, (0.0,) * 3, (0.0,) * 3
        q, w = self._q_est, self._w_est
        seq = self.sequencer
        b = self.estimator.bias
        h_sp = seq.height_sp_m
        # every piece has its fixed length (4 or 3); unpacking them is the cheapest build
        return (
            t, mission_t, 1, 1 if self.adaptive else 0, *q, *w, *cmd_q, *cmd_w, *q_r,
            h_sp if h_sp is not None else math.nan,
            self._h_est if self._h_est is not None else math.nan, self._vz_est,
            *u, *th, *lam, *td, *e, *tau_b, *tau_c, *res.tau_N_m, ach[0], ach[1], ach[2],
            res.thrust_total_N, ach[3], res.saturation, *b,
        )

    def _idle_row(self, t: int) -> tuple:
        q, w, b = self._q_est, self._w_est, self.estimator.bias
        return (t, -1, 0, 1 if self.adaptive else 0, q[0], q[1], q[2], q[3], w[0], w[1], w[2],
                *IDLE_MIDDLE, b[0], b[1], b[2])

    def log_row(self) -> tuple:
        """One row of VEHICLE_LOG_COLUMNS for the last tick."""
        return self._log

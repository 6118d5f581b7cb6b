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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

from controller.core.parameters import make_param_table
from controller.core.setup import SetupError, VehicleSetup
from controller.core.vehicle_api import (
    MODE_HOLD,
    MODE_MISSION,
    MODE_OFFBOARD,
    MODE_STABILIZED,
    BatteryReading,
    CommandResult,
    FlightMode,
    OffboardSetpoint,
    VehicleTelemetry,
)
from controller.law import quat
from controller.law.allocation import SAT_THRUST, Allocator, EscMap
from controller.law.baseline import AttitudeLaw, PaperBaseline
from controller.law.estimator import ComplementaryFilter, EstimatorGains
from controller.law.events import AdaptationSwitch, ControllerEvent
from controller.law.hedging import MotorModel
from controller.law.height import HeightGains, HeightHold
from controller.law.mrac import Mrac, MracGains
from controller.law.params import rotor_geometry
from controller.law.quat import HystereticSwitch
from controller.law.sequencer import Sequencer
from controller.law.trajectory import TrajectoryGenerator
from controller.peers.lee import LeeGeometric, lee_gains
from controller.peers.px4 import Px4Cascade, px4_gains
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

SUPPORTED_MODES = (MODE_STABILIZED, MODE_MISSION, MODE_HOLD, MODE_OFFBOARD)
AIRBORNE_HEIGHT_M = 0.25  # above this at arming the design rotor model starts at hover trim
TRUTH_STALE_US = 20_000  # older ground truth: the complementary filter stands in


def _xyz(prefix: str, suffix: str = "") -> tuple[str, str, str]:
    return tuple(f"{prefix}{i}{suffix}" for i in (1, 2, 3))  # type: ignore[return-value]


VEHICLE_LOG_COLUMNS: tuple[str, ...] = (
    "t_us", "mission_t_us", "armed", "adaptive",
    "est_qw", "est_qx", "est_qy", "est_qz", "est_p_rad_s", "est_q_rad_s", "est_r_rad_s",
    "cmd_qw", "cmd_qx", "cmd_qy", "cmd_qz", "cmd_p_rad_s", "cmd_q_rad_s", "cmd_r_rad_s",
    "ref_qw", "ref_qx", "ref_qy", "ref_qz",
    "height_sp_m", "height_est_m", "vz_up_est_m_s",
    "u1", "u2", "u3", "u4",
    "theta1_hat", "theta2_hat", "theta3_hat",
    "lambda1_hat", "lambda2_hat", "lambda3_hat",
    "taud1_hat", "taud2_hat", "taud3_hat",
    *_xyz("e", "_rad_s"),
    *_xyz("tau_b", "_N_m"), *_xyz("tau_c", "_N_m"), *_xyz("tau_sat", "_N_m"),
    *_xyz("tau_ach", "_N_m"),
    "thrust_cmd_N", "thrust_ach_N", "saturation",
    *_xyz("gyro_bias", "_rad_s"),
)
"""Columns of ``vehicle.csv``. Attitudes are logged as quaternions only: the ZYX Euler angles
of DESIGN §7 (``cmd_roll_deg`` ...) cost two conversions a tick and are derived after the
flight from ``cmd_q*`` and ``ref_q*`` by ``missions.telemetry``."""

# An idle (disarmed) row from cmd_qw to the gyro bias: NaN, but 0 for the motor commands and
# the saturation flags; the estimate before it and the gyro bias after it are filled per tick.
_IDLE_MIDDLE = tuple(
    0.0 if c in ("u1", "u2", "u3", "u4") else 0 if c == "saturation" else math.nan
    for c in VEHICLE_LOG_COLUMNS[
        VEHICLE_LOG_COLUMNS.index("cmd_qw"):VEHICLE_LOG_COLUMNS.index("gyro_bias1_rad_s")
    ]
)

LawFactory = Callable[["FlightCore"], AttitudeLaw]


def _paper_law(core: FlightCore) -> AttitudeLaw:
    p = core.params
    return PaperBaseline(core.design.inertia_kg_m2, p.get("ATT_KQ"), p.get("ATT_KW"),
                         core._switch())


# Control laws by VehicleSetup.law: the paper's and the peer laws "px4" and "lee".
def _px4_law(core: FlightCore) -> AttitudeLaw:
    return Px4Cascade(core.design, core.geometry, core.dt, px4_gains(core.params.get))


def _lee_law(core: FlightCore) -> AttitudeLaw:
    return LeeGeometric(core.design, lee_gains(core.params.get))


LAW_FACTORIES: dict[str, LawFactory] = {"paper": _paper_law, "px4": _px4_law, "lee": _lee_law}


@dataclass(slots=True)
class CoreCounters:
    """What the flight core counted (``firmware/law`` keeps the same ``fc_counters``).

    ticks : sensor frames stepped; bad_sensor_frames : frames with a non-finite accel or gyro
    value (the estimator skips them); truth_stale_ticks : ticks of the truth estimator flown
    on the filter because HIL_STATE_QUATERNION was older than TRUTH_STALE_US;
    non_increasing_time : frames whose time_usec did not advance (refused with ValueError);
    refused_gains : parameter changes the peer laws refused (``gain_error`` says why).
    """

    ticks: int = 0
    bad_sensor_frames: int = 0
    truth_stale_ticks: int = 0
    non_increasing_time: int = 0
    refused_gains: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class FlightCore:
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
        self.estimator = ComplementaryFilter(self._estimator_gains(), d.gravity_m_s2, self.dt)
        self.sequencer = Sequencer()
        self.sequencer.load(setup.events)
        self.generator = TrajectoryGenerator(self.params.get("ATT_W0"), self.params.get("ATT_D"),
                                             self.dt, self._switch())
        self._bind_law(LAW_FACTORIES[setup.law](self))
        self.mrac = Mrac(d, self._mrac_gains(), self.dt) if self._augment else None
        self.height = HeightHold(d.mass_kg, d.gravity_m_s2, self._height_gains(), self.dt)
        self._hover_f = d.weight_N / 4.0
        self._f_total_max = 4.0 * d.thrust_max_N
        self._theta_D = d.theta_D  # the log's stand-ins without MRAC (computed once)
        self._lambda_D = d.lambda_D
        self._gnd_alt = self.params.get("EST_GND_ALT")  # the truth height's reference
        # state
        self.armed = False
        self.mode: FlightMode = MODE_MISSION if setup.events else MODE_STABILIZED
        self.adaptive = bool(self.params.get("ADAPTIVE")) and self._augment
        self._adaptive_was = False
        self._tg_hedge = bool(self.params.get("ATT_TG_HEDGE"))
        self._pch = bool(self.params.get("MRAC_PCH"))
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
    def _switch(self) -> HystereticSwitch | None:
        if self.params.get("ATT_HYST"):
            return HystereticSwitch(self.params.get("ATT_HYST_DLT"))
        return None

    def _retuned_switch(self, switch: HystereticSwitch | None) -> HystereticSwitch | None:
        """``switch`` while it matches ATT_HYST and ATT_HYST_DLT (its memory kept), else the
        switch they ask for now."""
        if (switch is not None and self.params.get("ATT_HYST")
                and switch.delta == self.params.get("ATT_HYST_DLT")):
            return switch
        return self._switch()

    def _bind_law(self, law: AttitudeLaw) -> None:
        """Fly ``law``, with its optional hooks (PX4: saturation feedback, land detector)."""
        self.law = law
        self._sat_feedback = getattr(law, "saturation_feedback", None)
        self._set_landed = getattr(law, "set_landed", None)

    def _estimator_gains(self) -> EstimatorGains:
        p = self.params.get
        return EstimatorGains(
            k_p=p("EST_KP"), k_i=p("EST_KI"), k_mag=p("EST_KMAG"), bias_max=p("EST_BIAS_MAX"),
            acc_gate=p("EST_ACC_GATE"), tilt_gate_rad=p("EST_TILT_GATE"),
            vel_w_rad_s=p("EST_VEL_W"), mag_decl_rad=p("EST_MAG_DECL"),
            height_w_rad_s=p("EST_HGT_W"), ground_alt_m=p("EST_GND_ALT"),
        )

    def _mrac_gains(self) -> MracGains:
        p = self.params.get
        return MracGains(
            k_e=p("MRAC_KE"), gamma_theta=p("MRAC_G_THETA"), gamma_ell=p("MRAC_G_LAMBDA"),
            gamma_tau=p("MRAC_G_TAU"), sigma_theta=p("MRAC_S_THETA"),
            sigma_ell=p("MRAC_S_LAMBDA"), sigma_tau=p("MRAC_S_TAU"), k_f=p("MRAC_KF"),
            theta_max=p("MRAC_TH_MAX"), ell_min=p("MRAC_L_MIN"), ell_max=p("MRAC_L_MAX"),
            tau_d_max=p("MRAC_TAUD_MAX"), eps=p("MRAC_PROJ_EPS"),
        )

    def _height_gains(self) -> HeightGains:
        p = self.params.get
        return HeightGains(k_p=p("HGT_KP"), k_d=p("HGT_KD"), k_i=p("HGT_KI"),
                           i_max=p("HGT_I_MAX"), a_max=p("HGT_ACC_MAX"),
                           v_max=p("HGT_V_MAX"), cos_min=p("HGT_COS_MIN"),
                           kappa_tau_s=p("HGT_KAPPA_TAU"))

    def params_changed(self) -> None:
        """Rebuild the gains from the table (state kept: estimates, integrators, filters)."""
        p = self.params
        self._params_version = p.version
        self.estimator.set_gains(self._estimator_gains())
        self._gnd_alt = p.get("EST_GND_ALT")
        gen = self.generator
        gen.set_gains(p.get("ATT_W0"), p.get("ATT_D"))
        gen.switch = self._retuned_switch(gen.switch)
        law = self.law
        if isinstance(law, PaperBaseline):
            law.k_q, law.k_w = p.get("ATT_KQ"), p.get("ATT_KW")
            law.switch = self._retuned_switch(law.switch)
        elif hasattr(law, "update_gains"):
            try:
                law.update_gains(p.get)  # retune in flight, integrators kept
            except ValueError as exc:  # e.g. a filter cutoff above half the tick rate
                self.counters.refused_gains += 1
                self.gain_error = str(exc)  # the law keeps flying its previous gains
        else:
            self._bind_law(LAW_FACTORIES[self.setup.law](self))
        if self.mrac is not None:
            self.mrac.set_gains(self._mrac_gains())
        self.height.gains = self._height_gains()
        self._tg_hedge = bool(p.get("ATT_TG_HEDGE"))
        self._pch = bool(p.get("MRAC_PCH"))
        self.adaptive = bool(p.get("ADAPTIVE")) and self._augment

    # -- VehicleControl ------------------------------------------------------------------
    def arm(self) -> CommandResult:
        if self.armed:
            return CommandResult(True, "already armed")
        self.armed = True
        self._flying = False  # initialised on the next tick
        return CommandResult(True)

    def disarm(self) -> CommandResult:
        self.armed = False
        self._flying = False
        self.t_start_us = None
        return CommandResult(True)

    def set_adaptation(self, enabled: bool) -> CommandResult:
        if not self._augment:
            return CommandResult(False, f"law {self.setup.law!r} has no MRAC augmentation")
        self.params.set("ADAPTIVE", 1 if enabled else 0)
        self._params_version = self.params.version
        self.adaptive = bool(enabled)
        return CommandResult(True)

    def set_mode(self, mode: FlightMode) -> CommandResult:
        if mode not in SUPPORTED_MODES:
            names = ", ".join(str(m) for m in SUPPORTED_MODES)
            return CommandResult(False, f"mode {mode} not supported (this vehicle flies {names};"
                                 " it has no position controller)")
        if mode == MODE_OFFBOARD and self._offboard is None:
            return CommandResult(False, "offboard needs a set point first (SET_ATTITUDE_TARGET)")
        if mode != self.mode and self._flying:
            self._hold_here()
        self.mode = mode
        return CommandResult(True)

    def set_offboard_setpoint(self, setpoint: OffboardSetpoint) -> None:
        if setpoint.q_NB_sp is None and setpoint.omega_B_sp_rad_s is None:
            raise ValueError("offboard set point without attitude and without rates")
        self._offboard = setpoint

    def load_mission(self, events: Sequence[ControllerEvent]) -> CommandResult:
        try:
            self.sequencer.load(events)
        except ValueError as exc:
            return CommandResult(False, str(exc))
        return CommandResult(True)

    def clear_mission(self) -> CommandResult:
        self.sequencer.clear()
        return CommandResult(True)

    def mission_events(self) -> tuple[ControllerEvent, ...]:
        return self.sequencer.items

    def set_mission_current(self, seq: int) -> CommandResult:
        try:
            self.sequencer.set_current(seq)
        except ValueError as exc:
            return CommandResult(False, str(exc))
        return CommandResult(True)

    def pop_reached(self) -> list[int]:
        return self.sequencer.pop_reached()

    def _omega_cmd_B(self) -> quat.Vec3:
        """The command rate ω_c of the last tick in body components (telemetry)."""
        cmd_q, cmd_w, q = self._cmd_last
        return quat.rotate_inv(quat.mul(quat.conj(cmd_q), q), cmd_w)

    def telemetry(self) -> VehicleTelemetry:
        s = self.last_sensor
        est = self.estimator
        have = self._have_sensor and est.ready
        mr = self.mrac
        zero = (0.0, 0.0, 0.0)
        f_cmd = self._log[self._i_thrust] if self._flying else 0.0
        h = self._h_est
        return VehicleTelemetry(
            t_us=self.t_us,
            armed=self.armed,
            mode=self.mode,
            hil_connected=self._have_sensor,
            q_NB=self._q_est if have else None,
            omega_B_rad_s=self._w_est if have else None,
            q_NB_cmd=self._cmd_last[0] if self._flying else None,  # this tick's q_c
            omega_B_cmd_rad_s=self._omega_cmd_B() if self._flying else None,
            thrust_cmd=f_cmd / self._f_total_max,
            accel_B_m_s2=s.accel_B_m_s2 if s is not None else None,
            gyro_B_rad_s=s.gyro_B_rad_s if s is not None else None,
            mag_B_gauss=s.mag_B_gauss if s is not None else None,
            abs_pressure_hPa=s.abs_pressure_hPa if s is not None else None,
            temperature_degC=s.temperature_degC if s is not None else None,
            pressure_alt_m=s.pressure_alt_m if s is not None else None,
            height_m=h,
            vz_up_m_s=self._vz_est if h is not None else None,
            adaptive=self.adaptive,
            theta_hat=tuple(mr.theta_hat) if mr else zero,
            lambda_hat=mr.lambda_hat if mr else self._lambda_D,
            tau_d_hat=tuple(mr.tau_d_hat) if mr else zero,
            landed=not self._flying or (h is not None and h < 0.1),
            mission_current=self.sequencer.current,
            mission_count=len(self.sequencer.items),
            mission_t_us=None if self.t_start_us is None else self.t_us - self.t_start_us,
            gps=self.last_gps,
            battery=self.battery,
            motor_u=self._log[self._i_u1:self._i_u1 + 4] if self._flying else (0.0,) * 4,
        )

    # -- the tick ------------------------------------------------------------------------
    _q_est: quat.Quat = quat.IDENTITY
    _w_est: quat.Vec3 = (0.0, 0.0, 0.0)
    _h_est: float | None = None
    _vz_est = 0.0
    _est_ok = False
    _cmd_last: tuple = (quat.IDENTITY, (0.0, 0.0, 0.0), quat.IDENTITY)  # q_c, ω_c, q
    _i_thrust = VEHICLE_LOG_COLUMNS.index("thrust_cmd_N")
    _i_u1 = VEHICLE_LOG_COLUMNS.index("u1")

    def tick(self, sensor, truth=None, gps=None, log: Callable[[tuple], object] | None = None):
        """The vehicle's tick, the one body the vehicle process, the in-memory runner and the
        test harness fly: the latest ``GpsFrame`` (None: none yet), ``step``, then ``log`` (a
        ``TickLog.append`` or ``list.append``) gets the tick's row of VEHICLE_LOG_COLUMNS.
        Returns the actuator frame that answers ``sensor``."""
        if gps is not None:
            self.last_gps = gps
            self.estimator.gps(gps)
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

    def set_gps(self, gps) -> None:
        """The latest HIL_GPS fix, for the estimator's acceleration compensation (and the
        ground link's position telemetry)."""
        self.last_gps = gps
        self.estimator.gps(gps)

    def set_battery(self, reading: BatteryReading) -> None:
        """The latest battery measurement (ground telemetry only: the law does not use it)."""
        self.battery = reading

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

    def _hold_here(self) -> None:
        """Hold the current command attitude (level, current heading) and height."""
        yaw = quat.to_euler_zyx(self.generator.q_c)[2]
        self.sequencer.hold(0.0, 0.0, yaw, self._h_est)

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
                *_IDLE_MIDDLE, b[0], b[1], b[2])

    def log_row(self) -> tuple:
        """One row of VEHICLE_LOG_COLUMNS for the last tick."""
        return self._log

"""``Simulator``: the plant's tick (docs/architecture.md §2, §3, §5).

    sim = Simulator(setup)
    sensor, gps, truth = sim.frames()    # this tick's outgoing frames (t_us = (k+1) dt_us)
    sim.advance(actuator)                # the reply to this tick: events, rotors, physics
    row = sim.truth_row()                # PLANT_LOG_COLUMNS of the tick just simulated

Tick k carries ``t_us = (k + 1) * dt_us``. Its frames describe the state at ``t_us``; the
actuator frame that answers it is applied from ``t_us`` to ``t_us + dt_us``; the log row of
tick k holds the state at ``t_us`` and the command applied from there on, so that it joins
the vehicle's row of the same ``t_us`` (which holds the command it computed from that
state).

**Flight start** is the tick of the first armed actuator frame; **mission time** is
``t_us − t_start_us``; ``armed_reply_t_us`` is the ``time_usec`` that frame answered (the
vehicle's own flight start: in real time a reply is applied a tick or more after the frame it
answers); plant events run at the start of the first tick whose mission time
is >= their ``t_us``, before the physics of that tick. Before flight start the vehicle is
held at its start pose with the rotors at trim (``start = "hover"``) or rests on the ground
(``start = "ground"``, rotors following the commands: disarmed means spin down).
``advance_held()`` is the boot-phase tick: time advances, nothing moves.

One tick = ``substeps`` physics steps; each applies the rotor wrench about the current centre
of mass, any disturbance, and the gyroscopic correction (``plant.physics.world``), steps PyBullet
and advances the rotor lag. The accelerometer's specific force is the finite difference of the
body origin's velocity over the tick minus gravity (so ground contact and the lever arm of a
shifted centre of mass are included), rotated into FRD.
"""

from __future__ import annotations

import numpy as np

from hil_bridge.records import (
    FIELDS_BARO,
    FIELDS_IMU,
    FIELDS_MAG,
    MODE_FLAG_SAFETY_ARMED,
    ActuatorFrame,
    GpsFrame,
    GroundTruthFrame,
    SensorFrame,
    new_sensor_frame,
)
from plant.model import frames
from plant.model.baro import Baro
from plant.model.battery import Battery, BatteryParams, BatteryState
from plant.model.events import AttachPayload, DetachPayload, Disturbance, MotorEfficiency
from plant.model.frames import BodyState
from plant.model.gps import Gps, reproject
from plant.model.imu import Imu
from plant.model.mag import Mag
from plant.model.payload import MassProperties, add_point_mass, vehicle_mass_properties
from plant.model.rotors import Rotors
from plant.model.setup import PlantSetup
from plant.physics.world import World

MSG_ID_HIL_GPS = 113
MSG_ID_HIL_STATE_QUATERNION = 115

_ZERO3 = (0.0, 0.0, 0.0)
GROUND_SETTLE_S = 0.3


class Simulator:
    """The plant of one ``PlantSetup`` (owns the PyBullet world, rotors, sensors, events).

    setup : the flight.
    gui : open PyBullet's GUI (the physics is the same).
    """

    def __init__(self, setup: PlantSetup, *, gui: bool = False):
        self.setup = setup
        v = setup.vehicle
        s = setup.sensors
        self.dt_us = setup.dt_us
        self.dt_s = self.dt_us * 1e-6
        self.substeps = setup.substeps
        self.physics_dt_s = self.dt_s / self.substeps
        self.geometry = setup.geometry_profile()
        self._g = v.gravity_m_s2
        seeds = np.random.SeedSequence(setup.seed).spawn(4)
        gens = [np.random.Generator(np.random.PCG64(sq)) for sq in seeds]
        self.imu = Imu(s, self.dt_s, gens[0])
        self.baro = Baro(s, gens[1])
        self.mag = Mag(s, gens[2])
        self.gps = Gps(s, gens[3])
        self.battery = Battery(BatteryParams(), v.moment_coefficient_m,
                               v.thrust_coefficient_N_s2_rad2)
        self._battery_period = round(1e6 / self.battery.params.rate_hz)
        self._battery_sample: BatteryState | None = None
        self.rotors = Rotors(v, self.geometry, self.physics_dt_s)
        self._mass_stack: list[MassProperties] = [vehicle_mass_properties(v)]
        self._payload_stack: list[float] = []
        self._payload_kg = 0.0
        self._held = setup.start == "hover"
        q0 = frames.quat_from_euler_zyx(0.0, 0.0, setup.start_yaw_rad)
        if setup.start == "hover":
            p0 = (0.0, 0.0, -setup.start_height_m)
            w_h = v.hover_rotor_speed_rad_s()
            self.rotors.set_speeds((w_h, w_h, w_h, w_h))
        else:
            p0 = (0.0, 0.0, -v.collision_half_extents_m[2])
        self.world = World(dt_s=self.physics_dt_s, gravity_m_s2=self._g, gui=gui)
        self.world.add_vehicle(
            self._mass_stack[0], v.collision_half_extents_m, BodyState(p0, q0, _ZERO3, _ZERO3),
            self.geometry.rotor_positions_B_m,
        )
        if setup.start == "ground":
            self._settle_on_ground()
        self._state = self.world.read()
        self.tick = 0
        self.t_us = self.dt_us
        self.t_start_us: int | None = None
        self.armed_reply_t_us: int | None = None
        self._events = list(setup.events)
        self._next_event = 0
        self._disturbances: list[Disturbance] = []
        self._dist_torque = _ZERO3
        self._dist_force = _ZERO3
        self._duration_us = setup.duration_us
        # stream schedules [µs]; intervals from the rates (None: off)
        self._mag_period = round(1e6 / s.mag_rate_hz)
        self._baro_period = round(1e6 / s.baro_rate_hz)
        self._default_period: dict[int, int | None] = {
            MSG_ID_HIL_GPS: round(1e6 / s.gps_rate_hz),
            MSG_ID_HIL_STATE_QUATERNION: (
                round(1e6 / s.ground_truth_rate_hz) if s.ground_truth_rate_hz > 0 else None
            ),
        }
        self._gps_period = self._default_period[MSG_ID_HIL_GPS]
        self._truth_period = self._default_period[MSG_ID_HIL_STATE_QUATERNION]
        t0 = self.t_us  # every stream has its first sample on the first tick
        self._next_mag = self._next_baro = self._next_gps = self._next_truth = t0
        self._next_battery = t0
        self._mag = (0.0, 0.0, 0.0)
        self._baro = (0.0, 0.0, 0.0)
        self._row: tuple | None = None
        self._specific_force_B = frames.rotate_inv(self._state.q_NB, (0.0, 0.0, -self._g))
        self._frames = self._sample()

    # -- public API ------------------------------------------------------------------------
    def frames(self) -> tuple[SensorFrame, GpsFrame | None, GroundTruthFrame | None]:
        """This tick's outgoing frames: HIL_SENSOR, and HIL_GPS / HIL_STATE_QUATERNION when
        due at their rates (else None)."""
        return self._frames

    @property
    def battery_sample(self) -> BatteryState | None:
        """This tick's battery sample when one is due (``BatteryParams.rate_hz``), else None."""
        return self._battery_sample

    @property
    def mission_time_us(self) -> int | None:
        """Mission time of the current tick [µs]; None before flight start."""
        return None if self.t_start_us is None else self.t_us - self.t_start_us

    @property
    def started(self) -> bool:
        return self.t_start_us is not None

    @property
    def finished(self) -> bool:
        """True once the mission time of the current tick reaches ``duration_s``."""
        d = self._duration_us
        return d is not None and self.t_start_us is not None and self.t_us - self.t_start_us >= d

    @property
    def state(self) -> BodyState:
        """True state of the body origin at the current tick."""
        return self._state

    @property
    def mass_properties(self) -> MassProperties:
        return self._mass_stack[-1]

    @property
    def payload_kg(self) -> float:
        """Total mass of the payloads attached now [kg] (their sum, exactly)."""
        return self._payload_kg

    @property
    def specific_force_B_m_s2(self) -> tuple[float, float, float]:
        """True specific force at the current tick (what the accelerometer senses), FRD."""
        return self._specific_force_B

    def set_stream_interval(self, msg_id: int, interval_us: int) -> bool:
        """SET_MESSAGE_INTERVAL for HIL_STATE_QUATERNION (115) or HIL_GPS (113):
        ``interval_us`` > 0 sets it, 0 restores the default, −1 turns the stream off.
        Returns False for a message this plant does not stream."""
        if msg_id not in self._default_period:
            return False
        if interval_us == 0:
            period = self._default_period[msg_id]
        elif interval_us < 0:
            period = None
        else:
            period = int(interval_us)
        if msg_id == MSG_ID_HIL_STATE_QUATERNION:
            self._truth_period = period
            self._next_truth = self.t_us + self.dt_us
        else:
            self._gps_period = period
            self._next_gps = self.t_us + self.dt_us
        return True

    def advance(self, actuator: ActuatorFrame | None) -> None:
        """Apply the reply to the current tick and simulate one tick.

        actuator : the HIL_ACTUATOR_CONTROLS answering this tick; None when there is none
            (link lost): the rotors are stopped like a disarmed command.
        """
        t = self.t_us
        armed = actuator is not None and actuator.mode & MODE_FLAG_SAFETY_ARMED != 0
        if self.t_start_us is None and armed:
            self.t_start_us = t
            self.armed_reply_t_us = actuator.t_us
            self._held = False
        if self.t_start_us is not None:
            self._run_events(t - self.t_start_us)
        rotors = self.rotors
        if actuator is None:
            rotors.stop()
        else:
            rotors.command(actuator.controls, armed)
        speeds = rotors.speeds_rad_s
        before = self._state
        cmd = rotors.commands
        self._row = (
            t, *before.q_NB, *before.omega_B_rad_s, *before.p_N_m, *before.v_N_m_s,
            *speeds, *cmd, 1 if armed else 0, self._payload_kg, *self._dist_torque,
            *self._dist_force,
        )
        if self._held:
            self._hold_tick()
            return
        world = self.world
        com = self._mass_stack[-1].com_B_m
        cx, cy = com[0], com[1]
        dtx, dty, dtz = self._dist_torque
        dfx, dfy, dfz = self._dist_force
        state = before
        for _ in range(self.substeps):
            thrust, tx, ty, tz = rotors.wrench_B(cx, cy)
            world.apply_wrench((dfx, dfy, dfz - thrust), (tx + dtx, ty + dty, tz + dtz), state)
            world.step()
            rotors.step()
            state = world.read()
        self._state = state
        inv_dt = 1.0 / self.dt_s
        v0, v1 = before.v_N_m_s, state.v_N_m_s
        self._specific_force_B = frames.rotate_inv(
            state.q_NB,
            ((v1[0] - v0[0]) * inv_dt, (v1[1] - v0[1]) * inv_dt,
             (v1[2] - v0[2]) * inv_dt - self._g),
        )
        self.tick += 1
        self.t_us += self.dt_us
        self._frames = self._sample()

    def start_mission(self, t_us: int, events: tuple = ()) -> None:
        """Restart mission time at ``t_us`` (a tick time) with ``events`` (mission time):
        for an autopilot that flies its own take-off first, so that the mission and its
        plant events begin after it."""
        from plant.model.events import check_sequence

        self.t_start_us = t_us
        self._events = list(check_sequence(tuple(events)))
        self._next_event = 0
        self._disturbances = []
        self._sum_disturbances()

    def advance_held(self) -> None:
        """A boot-phase tick (no actuator frame yet): time advances, the vehicle is held
        still, the rotors keep their speeds, the sensors sample (noise included)."""
        self._row = None
        self._hold_tick()

    def truth_row(self) -> tuple:
        """The ``PLANT_LOG_COLUMNS`` row of the tick just simulated by ``advance``."""
        if self._row is None:
            raise RuntimeError("truth_row(): no tick has been simulated by advance() yet")
        return self._row

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals -------------------------------------------------------------------------
    def _settle_on_ground(self) -> None:
        """Let the contact settle (0.3 s of physics, rotors off) so that the vehicle really
        rests on the ground at tick 0 (deterministic; the residual creep of Bullet's contact
        solver is below 1e-5 m/s)."""
        world = self.world
        for _ in range(round(GROUND_SETTLE_S / self.physics_dt_s)):
            world.step()

    def _hold_tick(self) -> None:
        s = self._state
        self._state = BodyState(s.p_N_m, s.q_NB, _ZERO3, _ZERO3)
        if s.v_N_m_s != _ZERO3 or s.omega_B_rad_s != _ZERO3:
            self.world.reset(self._state)
        self._specific_force_B = frames.rotate_inv(s.q_NB, (0.0, 0.0, -self._g))
        self.tick += 1
        self.t_us += self.dt_us
        self._frames = self._sample()

    def _run_events(self, mission_t_us: int) -> None:
        if self._disturbances:
            alive = [d for d in self._disturbances if mission_t_us < d.t_us + d.duration_us]
            if len(alive) != len(self._disturbances):
                self._disturbances = alive
                self._sum_disturbances()
        events = self._events
        while self._next_event < len(events) and events[self._next_event].t_us <= mission_t_us:
            ev = events[self._next_event]
            self._next_event += 1
            if isinstance(ev, AttachPayload):
                mp = add_point_mass(self._mass_stack[-1], ev.mass_kg, ev.position_B_m)
                self._mass_stack.append(mp)
                self._payload_stack.append(ev.mass_kg)
                self._mass_changed()
            elif isinstance(ev, DetachPayload):
                self._mass_stack.pop()
                self._payload_stack.pop()
                self._mass_changed()
            elif isinstance(ev, Disturbance):
                if mission_t_us < ev.t_us + ev.duration_us:
                    self._disturbances.append(ev)
                    self._sum_disturbances()
            elif isinstance(ev, MotorEfficiency):
                self.rotors.set_efficiency(ev.motor, ev.factor)

    def _mass_changed(self) -> None:
        """After a payload attach or detach: rebuild the body with the top of the stack."""
        self._payload_kg = sum(self._payload_stack)
        self.world.set_mass_properties(self._mass_stack[-1])
        self._state = self.world.read()

    def _sum_disturbances(self) -> None:
        t = [0.0, 0.0, 0.0]
        f = [0.0, 0.0, 0.0]
        for d in self._disturbances:
            for i in range(3):
                t[i] += d.torque_B_N_m[i]
                f[i] += d.force_B_N[i]
        self._dist_torque = (t[0], t[1], t[2])
        self._dist_force = (f[0], f[1], f[2])

    def _sample(self) -> tuple[SensorFrame, GpsFrame | None, GroundTruthFrame | None]:
        t = self.t_us
        st = self._state
        f_B = self._specific_force_B
        accel, gyro = self.imu.sample(f_B, st.omega_B_rad_s)
        fields = FIELDS_IMU
        if t >= self._next_mag:
            self._mag = self.mag.sample(st.q_NB)
            fields |= FIELDS_MAG
            self._next_mag = _next_due(self._next_mag, self._mag_period, t)
        home_alt = self.setup.sensors.home_alt_m
        if t >= self._next_baro:
            self._baro = self.baro.sample(t * 1e-6, home_alt - st.p_N_m[2])
            fields |= FIELDS_BARO
            self._next_baro = _next_due(self._next_baro, self._baro_period, t)
        pressure, p_alt, temp = self._baro
        sensor = new_sensor_frame((t, accel, gyro, self._mag, pressure, 0.0, p_alt, temp,
                                   fields, 0))
        gps = None
        if self._gps_period is not None and t >= self._next_gps:
            fix = self.gps.sample(st.p_N_m, st.v_N_m_s)
            gps = GpsFrame(
                t, fix.lat_deg, fix.lon_deg, fix.alt_m, fix.vel_N_m_s, fix.ground_speed_m_s,
                fix.cog_deg, fix.eph_m, fix.epv_m, 3, fix.satellites,
            )
            self._next_gps = _next_due(self._next_gps, self._gps_period, t)
        if t >= self._next_battery:
            self._battery_sample = self.battery.step(self.rotors.speeds_rad_s,
                                                     self._battery_period * 1e-6)
            self._next_battery = _next_due(self._next_battery, self._battery_period, t)
        else:
            self._battery_sample = None
        truth = None
        if self._truth_period is not None and t >= self._next_truth:
            s = self.setup.sensors
            lat, lon = reproject(st.p_N_m[0], st.p_N_m[1], s.home_lat_deg, s.home_lon_deg)
            truth = GroundTruthFrame(
                t, st.q_NB, st.omega_B_rad_s, lat, lon, home_alt - st.p_N_m[2], st.v_N_m_s, f_B,
            )
            self._next_truth = _next_due(self._next_truth, self._truth_period, t)
        return (sensor, gps, truth)


def _next_due(due_us: int, period_us: int, t_us: int) -> int:
    """The next sample time of a stream due at ``due_us`` and sampled at ``t_us``: one period
    on (so the mean rate is exact on any tick grid), never in the past."""
    due_us += period_us
    return due_us if due_us > t_us else t_us + period_us

"""One flight of the real PX4 SITL on our plant: plant loop in a thread, PX4 as a process,
MAVSDK as the ground station, an offboard attitude program in simulation time.

    flight = Px4Flight(setup, build, out_dir)        # setup: px4_quad_x, 250 Hz, ground
    result = flight.fly(Px4Plan(takeoff_m=2.5, hover_s=10.0))

The plant serves PX4's simulator link (TCP 4560+N, px4 lockstep policy) from a thread of
this process; PX4 (``missions.px4_sitl``) dials it. MAVSDK (``udpin://127.0.0.1:14540+N``)
waits until PX4 is ready to arm, then (wall clock, each wait bounded) arms, takes off to
``takeoff_m`` (PX4's own takeoff and position control), waits ``hover_s`` of simulation
time once PX4 is in hold and the truth within 0.1 m of the height (or 4 s after hold),
flies the offboard program if there is one, lands (PX4's land mode) and waits for
PX4 to disarm itself.

The offboard program runs in simulation time, on the plant's tick (``PlantLoop.on_tick``):
every tick, before the next HIL_SENSOR goes out, one SET_ATTITUDE_TARGET (attitude q_c and
collective thrust) is sent to PX4's GCS port (18570+N), so PX4 gets a set point at its own
250 Hz. The program switches PX4 to offboard (DO_SET_MODE) 0.2 s after its stream started;
its mission time 0 is the first tick in offboard, and it is timed in ticks from there. The
thrust comes from our height hold (a PD on the plant's true height above take-off plus the
hover thrust PX4 flew with just before, divided by the tilt's cos): offboard attitude carries
no altitude control of PX4's.
"""

from __future__ import annotations

import contextlib
import math
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from missions.px4_sitl import Px4Build, Px4Error, Px4Sitl
from plant.model.setup import PlantSetup

Quat = tuple[float, float, float, float]
# program(mission_t_us) -> the attitude command q_NB for that tick
AttitudeProgram = Callable[[int], Quat]
MAIN_MODE_OFFBOARD = 6
SUB_MODE_TAKEOFF, SUB_MODE_LOITER = 2, 3  # of main mode AUTO (4)
SETTLED_M, SETTLE_S = 0.1, 4.0
HOLD_TIMEOUT_S = 1.0
OFFBOARD_LEAD_S = 0.2
_MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1


@dataclass(frozen=True)
class Px4Plan:
    """What to fly.

    takeoff_m : take-off height above the ground [m] (PX4's takeoff to MIS_TAKEOFF_ALT).
    ground_s : simulation time on the ground between PX4 ready and arming [s].
    hover_s : simulation time of hover once the truth reached the height [s].
    program : offboard attitude program (None: hover and land).
    program_s : its length in mission time [s].
    tail_s : simulation time kept running after the disarm (the ULog flushes) [s].
    plant_events : the plant's events, run on the program's mission time (started with it).
    """

    takeoff_m: float = 2.5
    ground_s: float = 2.0
    hover_s: float = 10.0
    program: AttitudeProgram | None = None
    program_s: float = 0.0
    tail_s: float = 0.5
    plant_events: tuple = ()


@dataclass(frozen=True)
class Px4FlightResult:
    """What happened, in simulation time [µs] of the plant's clock (= PX4's clock)."""

    instance: int
    ulog: Path
    t_ready_us: int
    t_arm_us: int
    t_hover_us: int  # PX4 in hold after the take-off, the truth within 0.1 m of the height
    t_offboard_us: int | None  # the program's mission time 0
    t_land_us: int
    t_disarm_us: int
    t_end_us: int
    takeoff_ground_m: float  # true down coordinate of the body at arming (NED) [m]
    wall_s: float
    sim_s: float
    counters: Any
    hover_wall_s: float  # wall time from t_hover_us to t_land_us (lockstep speed in hover)

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.nan


class _Program:
    """The offboard attitude program, run from the plant thread each tick."""

    def __init__(self, flight: Px4Flight, plan: Px4Plan):
        from pymavlink.dialects.v20 import common as mavlink

        self.flight = flight
        self.plan = plan
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.dest = ("127.0.0.1", flight.px4.gcs_local_port)
        self.mav = mavlink.MAVLink(None, srcSystem=246, srcComponent=190)
        self.target = flight.px4.system_id
        self.active = False
        self.t_stream_us: int | None = None
        self.t_zero_us: int | None = None
        self.hover_thrust = 0.5
        self.mode_sent = False
        self.height_sp_m = plan.takeoff_m
        self.yaw_q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.command_q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.program_done = False

    def send(self, msg: Any) -> None:
        with contextlib.suppress(BlockingIOError):
            self.sock.sendto(msg.pack(self.mav), self.dest)
        self.mav.seq = (self.mav.seq + 1) % 256

    def tick(self) -> None:
        sim = self.flight.sim
        t = sim.t_us
        if self.t_stream_us is None:
            self.t_stream_us = t
        in_offboard = self.flight.px4_main_mode == MAIN_MODE_OFFBOARD
        if not self.mode_sent and t - self.t_stream_us >= OFFBOARD_LEAD_S * 1e6:
            self.mode_sent = True
            self.send(self.mav.command_long_encode(
                self.target, 1, 176, 0, _MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                MAIN_MODE_OFFBOARD, 0, 0, 0, 0, 0))
        if self.t_zero_us is None and in_offboard:
            self.t_zero_us = t
            sim.start_mission(t, self.plan.plant_events)
        if self.t_zero_us is not None and self.plan.program is not None:
            mt = t - self.t_zero_us
            if mt >= self.plan.program_s * 1e6:
                self.program_done = True
            q = self.plan.program(mt)
        else:
            q = self.yaw_q
        self.command_q = q
        st = sim.state
        height = self.flight.ground_down_m - st.p_N_m[2]
        vz_up = -st.v_N_m_s[2]
        x, y = st.q_NB[1], st.q_NB[2]
        cos_tilt = max(0.5, 1.0 - 2.0 * (x * x + y * y))
        thrust = (self.hover_thrust + 0.25 * (self.height_sp_m - height) - 0.2 * vz_up) / cos_tilt
        thrust = min(0.95, max(0.05, thrust))
        self.send(self.mav.set_attitude_target_encode(
            int(t // 1000) & 0xFFFFFFFF, self.target, 1, 0b0000_0111,
            [float(v) for v in q], 0.0, 0.0, 0.0, thrust))

    def close(self) -> None:
        self.sock.close()


class Px4Flight:
    """The plant of ``setup`` flown by a real PX4 (instance claimed on ``start``).

    setup : plant setup (use ``px4_setup``: 250 Hz, px4_quad_x, ground start).
    build : the PX4 SITL build; out_dir : where PX4's folder (``px4/``), plant.csv and
        flight.tlog go.
    """

    def __init__(self, setup: PlantSetup, build: Px4Build, out_dir: str | Path, *,
                 progress: TextIO | None = None, plant_log: bool = True):
        from plant.physics.simulator import Simulator

        self.setup = setup
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.px4 = Px4Sitl(build, self.out / "px4")
        self.progress = progress
        self.sim = Simulator(setup)
        self.plant_log = self.out / "plant.csv" if plant_log else None
        self.ground_down_m = self.sim.state.p_N_m[2]
        self.px4_main_mode = 0
        self.px4_sub_mode = 0
        self._stop = threading.Event()
        self._program: _Program | None = None
        self._stop_at_us: int | None = None
        self._loop_error: BaseException | None = None
        self.ticks_hook: list[Callable[[], None]] = []

    def _say(self, text: str) -> None:
        if self.progress is not None:
            print(text, file=self.progress, flush=True)

    # -- the plant thread -----------------------------------------------------------------
    def _on_tick(self) -> bool:
        prog = self._program
        if prog is not None:
            prog.tick()
        for hook in self.ticks_hook:
            hook()
        if self._stop.is_set():
            return True
        return self._stop_at_us is not None and self.sim.t_us >= self._stop_at_us

    def _run_plant(self, loop: Any) -> None:
        try:
            self.plant_result = loop.run()
        except BaseException as exc:  # reported by fly()
            self._loop_error = exc

    # -- main ------------------------------------------------------------------------------
    def fly(self, plan: Px4Plan, *, boot_timeout_s: float = 90.0,
            step_timeout_s: float = 120.0) -> Px4FlightResult:
        """Fly ``plan``; raises ``Px4Error`` naming the step that failed (PX4 always
        stopped, its ULog kept)."""
        from hil_bridge.link import MavLink
        from hil_bridge.transport import open_transport
        from missions.mavsdk_driver import DriverError, VehicleDriver
        from plant.process.simulator_link import PlantLoop

        n = self.px4.claim()
        transport = open_transport(f"tcpin:127.0.0.1:{self.px4.sim_port}")
        link = MavLink(transport, system_id=1, component_id=200,
                       tlog_path=self.out / "flight.tlog")
        # PX4 in lockstep answers every tick once its lockstep components ran: waiting up
        # to HOLD_TIMEOUT_S for it keeps the flight in true lockstep on a loaded machine
        # (Gazebo's 10 ms hold would fly on with stale commands whenever PX4 is late)
        loop = PlantLoop(self.sim, link, policy="px4", boot_timeout_s=boot_timeout_s,
                         hold_timeout_s=HOLD_TIMEOUT_S,
                         log_path=self.plant_log, on_tick=self._on_tick, spin_s=0.0)
        thread = threading.Thread(target=self._run_plant, args=(loop,), name="plant",
                                  daemon=True)
        t0 = time.perf_counter()
        driver = None
        marks: dict[str, int] = {}
        try:
            thread.start()
            self.px4.start()
            self._say(f"px4: instance {n} started (simulator TCP {self.px4.sim_port}, "
                      f"MAVSDK {self.px4.api_url})")
            try:
                driver = VehicleDriver(self.px4.api_url, connect_timeout_s=boot_timeout_s,
                                       log_path=self.out / "mavsdk.log")
            except DriverError as exc:
                raise Px4Error(f"{exc}\n{self._px4_tail()}") from None
            self._watch_mode(driver)
            self._wait(lambda: driver.telemetry.health_all_ok(), boot_timeout_s,
                       "PX4 ready to arm (health all ok)")
            marks["ready"] = self.sim.t_us
            self._wait_sim(marks["ready"] + plan.ground_s * 1e6, step_timeout_s, "ground")
            from mavsdk.plugins.action import ActionError

            try:
                driver.action.set_takeoff_altitude(float(plan.takeoff_m))
                marks["arm"] = self.sim.t_us
                ground_down = self.sim.state.p_N_m[2]
                driver.arm()
                driver.action.takeoff()
            except (ActionError, DriverError) as exc:
                raise Px4Error(f"PX4 arm/takeoff: {exc}\n{self._px4_tail()}") from None
            self._wait(lambda: self.px4_sub_mode == SUB_MODE_TAKEOFF, step_timeout_s,
                       "PX4 in takeoff mode")
            self._wait(lambda: self.px4_sub_mode == SUB_MODE_LOITER, step_timeout_s,
                       f"the take-off to {plan.takeoff_m} m (PX4 in hold)")
            # PX4 ends its take-off within NAV_MC_ALT_RAD of the height: the hover starts
            # once the truth is there too (or SETTLE_S after the switch to hold)
            t_hold = self.sim.t_us
            target = ground_down - plan.takeoff_m
            self._wait(lambda: abs(self.sim.state.p_N_m[2] - target) < SETTLED_M
                       or self.sim.t_us >= t_hold + SETTLE_S * 1e6, step_timeout_s,
                       "the climb to settle")
            marks["hover"] = self.sim.t_us
            wall_hover = time.perf_counter()
            if plan.program is not None:
                self._wait_sim(marks["hover"] + plan.hover_s * 1e6, step_timeout_s, "hover")
                prog = _Program(self, plan)
                prog.hover_thrust = self._hover_thrust()
                yaw = self.setup.start_yaw_rad
                prog.yaw_q = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
                self._program = prog
                self._wait(lambda: prog.t_zero_us is not None, step_timeout_s,
                           "PX4 in offboard")
                marks["offboard"] = prog.t_zero_us
                self._wait(lambda: prog.program_done, step_timeout_s, "the offboard program")
            else:
                self._wait_sim(marks["hover"] + plan.hover_s * 1e6, step_timeout_s, "hover")
            try:
                marks["land"] = self.sim.t_us
                hover_wall = time.perf_counter() - wall_hover
                driver.action.land()
            except ActionError as exc:
                raise Px4Error(f"PX4 land: {exc}\n{self._px4_tail()}") from None
            self._wait(lambda: self.px4_main_mode != MAIN_MODE_OFFBOARD, step_timeout_s,
                       "PX4 out of offboard")
            self._program = None
            self._wait(lambda: not driver.telemetry.armed(), step_timeout_s,
                       "PX4 landed and disarmed")
            marks["disarm"] = self.sim.t_us
            self._stop_at_us = marks["disarm"] + round(plan.tail_s * 1e6)
            thread.join(step_timeout_s)
            if thread.is_alive():
                raise Px4Error("the plant loop did not end after the flight")
            marks["end"] = self.sim.t_us
        finally:
            self._stop.set()
            if self._program is not None:
                self._program.close()
            if driver is not None:
                driver.close()
            self.px4.stop()
            thread.join(10.0)
            link.close()
            self.sim.close()
        wall = time.perf_counter() - t0
        if self._loop_error is not None:
            raise Px4Error(f"plant loop: {self._loop_error}")
        return Px4FlightResult(
            instance=n, ulog=self.px4.ulog_path(), t_ready_us=marks["ready"],
            t_arm_us=marks["arm"], t_hover_us=marks["hover"],
            t_offboard_us=marks.get("offboard"), t_land_us=marks["land"],
            t_disarm_us=marks["disarm"], t_end_us=marks["end"], takeoff_ground_m=ground_down,
            wall_s=wall, sim_s=marks["end"] * 1e-6, counters=link.counters.snapshot(),
            hover_wall_s=hover_wall,
        )

    def _hover_thrust(self) -> float:
        """PX4's collective thrust now: the mean of its four motor commands."""
        u = self.sim.rotors.commands
        return sum(u) / len(u)

    def _watch_mode(self, driver: Any) -> None:
        """Track PX4's main mode from its HEARTBEAT (custom_mode bits 16..23)."""
        import json

        from mavsdk.plugins.mavlink_direct import MavlinkDirect

        direct = MavlinkDirect(driver.system)

        def on_hb(msg: Any, _ud: Any) -> None:
            f = json.loads(msg.fields_json)
            if msg.component_id == 1:
                mode = int(f["custom_mode"])
                self.px4_main_mode = (mode >> 16) & 0xFF
                self.px4_sub_mode = (mode >> 24) & 0xFF

        self._mode_handle = direct.subscribe_message("HEARTBEAT", on_hb)
        self._direct = direct

    def _px4_tail(self, n: int = 15) -> str:
        lines = self.px4.log_text().splitlines()[-n:]
        return "\n".join(f"  px4> {line}" for line in lines)

    def _check(self) -> None:
        if self._loop_error is not None:
            raise Px4Error(f"plant loop: {self._loop_error}")
        if not self.px4.alive():
            raise Px4Error(f"PX4 exited (status {self.px4.popen.returncode})\n"
                           f"{self._px4_tail()}")

    def _wait(self, pred: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not pred():
            self._check()
            if time.monotonic() > deadline:
                raise Px4Error(f"timed out after {timeout_s:g} s of wall time waiting for "
                               f"{what} (sim t {self.sim.t_us * 1e-6:.2f} s)\n"
                               f"{self._px4_tail()}")
            time.sleep(0.01)

    def _wait_sim(self, t_us: float, timeout_s: float, what: str) -> None:
        self._wait(lambda: self.sim.t_us >= t_us, timeout_s, f"{what} (until sim t "
                   f"{t_us * 1e-6:.2f} s)")


CALIBRATED_ACCEL_BIAS_M_S2 = 0.01


def px4_setup(base: PlantSetup | None = None, **over: Any) -> PlantSetup:
    """``base`` with PX4's settings: 250 Hz, quad-X order, ground start (plus ``over``).

    PX4 flies calibrated sensors: a real vehicle's accelerometer offsets come from PX4's
    six-side calibration (``CAL_ACC*_OFF``; SITL keeps them 0 because a simulator delivers
    calibrated data, as Gazebo's and jMAVSim's do). So the accelerometer turn-on bias of
    DESIGN §5 (σ 0.05 m/s², an uncalibrated part, which our own estimator is built for)
    becomes the calibration's residual, σ ``CALIBRATED_ACCEL_BIAS_M_S2``, unless the setup
    sets a bias of its own. An uncalibrated 0.05 m/s² is unobservable on the ground and
    in hover: it tilts EKF2's attitude by b/g (up to 0.8° for the seeds tried), and the
    2-D magnetic heading fusion turns that into tan(63°) ≈ 2 times as much yaw error.
    """
    import dataclasses

    from plant.model.params import SensorParams

    base = base or PlantSetup()
    values: dict[str, Any] = dict(rate_hz=250, geometry="px4_quad_x", start="ground",
                                  duration_s=None)
    if base.sensors.accel_bias_turn_on_m_s2 == SensorParams().accel_bias_turn_on_m_s2:
        values["sensors"] = dataclasses.replace(
            base.sensors, accel_bias_turn_on_m_s2=CALIBRATED_ACCEL_BIAS_M_S2)
    values.update(over)
    return dataclasses.replace(base, **values)


__all__ = ["Px4Error", "Px4Flight", "Px4FlightResult", "Px4Plan", "px4_setup"]

"""``quadhil run MISSION --autopilot ardupilot``: ArduCopter SITL flies the plant over
ArduPilot's JSON physics link, driven by a ground script over MAVLink (pymavlink).

    extra = fly_ardupilot(mission, out_dir, options)   # then the runner's usual outputs

One process runs the plant (``plant.process.simulator_json.JsonPlantLoop``) and the ground script;
ArduCopter (``missions.ardupilot_sitl``) runs beside it with ``--speedup 100``, so lockstep
with the plant sets the pace. The script is called on every plant tick, before the tick's
JSON state goes back, and acts only at ticks of simulation time:

1. boot: asks for ATTITUDE_QUATERNION and ATTITUDE_TARGET at 250 Hz, sets GUIDED and sends
   MAV_CMD_COMPONENT_ARM_DISARM every simulated second until ArduCopter arms (its pre-arm
   checks wait for the EKF's position estimate on the GPS it synthesises from our pose);
2. arming is the flight start (the plant's first frame with the motors above MOT_PWM_MIN);
   the script sends MAV_CMD_NAV_TAKEOFF to ``[mission] start_height_m``;
3. ``TAKEOFF_S`` after arming the mission starts: mission time 0 (plant events are shifted
   by ``TAKEOFF_S``, so they run at their mission times). A mission with attitude events
   (``roll_pulses``, ``attitude``) is flown as GUIDED attitude targets: SET_ATTITUDE_TARGET
   with the reference q_r of the same ``controller.law.sequencer`` our vehicle runs, on every
   change and every 20 ms (ArduCopter drops a target after GUID_TIMEOUT), thrust 0.5 (=
   climb rate 0: ArduCopter holds the height); without them ArduCopter holds its GUIDED
   position. ``adaptation`` and ``height`` events have no ArduCopter counterpart here and
   are left out (said in the progress output);
4. at the mission's end: LAND, and the run ends when ArduCopter disarms on the ground.

The vehicle's side of the telemetry (estimate, command q_c = ArduCopter's attitude target,
reference q_r) comes from its streams (``missions.vehicle_stream``), from mission time 0 to
the mission's end; the plant's truth log covers the whole flight. ArduPilot's DataFlash log
is kept as ``dataflash.BIN``, its console output as ``arducopter.log``, the ground link's
MAVLink as ``flight.tlog``.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import math
import shutil
import sys
import termios
import time
from pathlib import Path
from typing import Any

from controller.law import quat
from controller.law.events import AttitudeStep, RollPulses
from controller.law.sequencer import Sequencer
from missions.ardupilot_sitl import ArduPilotSitl, SitlError, find_build
from plant.physics.plant_log import PLANT_LOG_COLUMNS

TAKEOFF_S = 10.0
SPEEDUP = 100.0
STREAM_HZ = 250.0
TARGET_PERIOD_US = 20_000
ARM_TIMEOUT_S = 120.0  # simulated: ArduCopter's EKF needs ~40 s for its GPS checks
LAND_TIMEOUT_S = 30.0  # simulated, from LAND to disarmed
CONNECT_TIMEOUT_S = 20.0
SAMPLE_WAIT_S = 10.0  # wall: the most a tick waits for ArduCopter's stream or its kernel
YAW_SAMPLE_AGE_US = 100_000  # the heading held is ArduCopter's estimate this long before
GUIDED, LAND = 4, 9  # ArduCopter custom modes
# SET_ATTITUDE_TARGET type_mask: ignore body roll, pitch, yaw rates (bits 0..2)
_IGNORE_RATES = 0b111
_MSG_ATTITUDE_QUATERNION, _MSG_ATTITUDE_TARGET = 31, 83
_ARMED = PLANT_LOG_COLUMNS.index("armed")


class FlightError(RuntimeError):
    """ArduCopter did not fly the mission (refused to arm, did not land ...)."""


class GroundScript:
    """The tick-driven ground station (``JsonPlantLoop.on_tick``); see the module docstring.

    conn : pymavlink connection to ArduCopter's SERIAL0.
    mission : the mission (its controller events become attitude targets).
    """

    def __init__(self, conn: Any, mission: Any, progress: Any = None):
        from pymavlink import mavutil

        self.m = conn
        self.mavlink = mavutil.mavlink
        self.mission = mission
        self.progress = progress
        self.phase = "boot"
        self.failure: str | None = None
        self.times_us: dict[str, int] = {}
        self.statustext: list[tuple[int, str]] = []
        self.attitude: list[tuple[float, ...]] = []
        self.target: list[tuple[float, ...]] = []
        self.yaw_rad = 0.0
        self._next_boot_us = 1_000_000
        self._streams_asked = False
        self._attitude_events = tuple(
            e for e in mission.controller_events if isinstance(e, AttitudeStep | RollPulses)
        )
        self._seq = Sequencer()
        self._seq.load(self._attitude_events)
        self._last_q: tuple[float, ...] | None = None
        self._last_sent_us = 0
        self._sent = False
        self._duration_us = round(mission.duration_s * 1e6)
        self._takeoff_us = round(TAKEOFF_S * 1e6)

    # -- messages in ---------------------------------------------------------------------
    def _read(self, t_us: int) -> None:
        m = self.m
        while True:
            msg = m.recv_msg()
            if msg is None:
                return
            kind = msg.get_type()
            if kind == "ATTITUDE_QUATERNION":
                self.attitude.append((float(msg.time_boot_ms), msg.q1, msg.q2, msg.q3, msg.q4,
                                      msg.rollspeed, msg.pitchspeed, msg.yawspeed))
            elif kind == "ATTITUDE_TARGET":
                q = msg.q
                self.target.append((float(msg.time_boot_ms), q[0], q[1], q[2], q[3],
                                    msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate))
            elif kind == "STATUSTEXT":
                text = msg.text.rstrip("\x00")
                self.statustext.append((t_us, text))
                self._say(f"ardupilot: {t_us * 1e-6:8.3f} s  {text}")

    def _say(self, text: str) -> None:
        if self.progress is not None:
            print(text, file=self.progress, flush=True)

    # -- commands out --------------------------------------------------------------------
    def _command(self, command: int, *params: float) -> None:
        p = (*params, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)[:7]
        self.m.mav.command_long_send(1, 1, command, 0, *p)
        self._sent = True

    def _ask_streams(self) -> None:
        for msg_id in (_MSG_ATTITUDE_QUATERNION, _MSG_ATTITUDE_TARGET):
            self._command(self.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / STREAM_HZ)

    def _set_mode(self, mode: int) -> None:
        self._command(self.mavlink.MAV_CMD_DO_SET_MODE,
                      self.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)

    def _attitude_target(self, t_us: int, q: tuple[float, ...]) -> None:
        self.m.mav.set_attitude_target_send(
            t_us // 1000, 1, 1, _IGNORE_RATES, [float(x) for x in q], 0.0, 0.0, 0.0, 0.5)
        self._sent = True
        self._last_q = q
        self._last_sent_us = t_us

    # -- the tick ------------------------------------------------------------------------
    def __call__(self, sim: Any) -> bool:
        t = sim.t_us
        self._read(t)
        # armed / disarmed from the plant's own frame (motors above MOT_PWM_MIN), not from a
        # HEARTBEAT whose arrival tick depends on the host: every decision below is taken at
        # a tick fixed by the simulation
        armed = sim.truth_row()[_ARMED] > 0.0
        phase = self.phase
        if phase == "boot":
            if armed:
                self.times_us["armed"] = sim.t_start_us
                self._command(self.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0,
                              self.mission.start_height_m)
                self.times_us["takeoff_cmd"] = t
                self.phase = "takeoff"
                self._say(f"ardupilot: armed at {sim.t_start_us * 1e-6:.3f} s, takeoff to "
                          f"{self.mission.start_height_m} m")
            elif t >= self._next_boot_us:
                self._next_boot_us += 1_000_000
                if not self._streams_asked:
                    self._ask_streams()
                    self._streams_asked = True
                if t > ARM_TIMEOUT_S * 1e6:
                    return self._fail(f"ArduCopter did not arm within {ARM_TIMEOUT_S:g} s of "
                                      "simulated time")
                self._set_mode(GUIDED)
                self._command(self.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        elif phase == "takeoff":
            if not armed:
                return self._fail("ArduCopter disarmed during the takeoff")
            if t - self.times_us["armed"] >= self._takeoff_us:
                self.times_us["mission_start"] = t
                self.yaw_rad = self._estimated_yaw(t - YAW_SAMPLE_AGE_US)
                self._seq.hold(0.0, 0.0, self.yaw_rad, None)
                self.phase = "mission"
                self._say(f"ardupilot: mission start at {t * 1e-6:.3f} s ("
                          f"{len(self._attitude_events)} attitude events as GUIDED targets)")
        elif phase == "mission":
            mt = t - self.times_us["mission_start"]
            if self._attitude_events:
                s = self._seq
                s.step(mt)
                q = quat.from_euler_zyx(s.roll_ref_rad, s.pitch_rad, s.yaw_rad)
                if q != self._last_q or t - self._last_sent_us >= TARGET_PERIOD_US:
                    self._attitude_target(t, q)
            if mt >= self._duration_us:
                self.times_us["land_cmd"] = t
                self._set_mode(LAND)
                self.phase = "land"
                self._say(f"ardupilot: mission end at {t * 1e-6:.3f} s, LAND")
        elif phase == "land":
            if not armed:
                self.times_us["disarmed"] = t
                self.phase = "done"
                self._say(f"ardupilot: landed and disarmed at {t * 1e-6:.3f} s")
                return True
            if t - self.times_us["land_cmd"] > LAND_TIMEOUT_S * 1e6:
                return self._fail(f"ArduCopter did not land and disarm within "
                                  f"{LAND_TIMEOUT_S:g} s of LAND")
            if t - self._last_sent_us >= 1_000_000:
                self._last_sent_us = t
                self._set_mode(LAND)  # in case the first one was lost
        else:
            return True
        if self._sent:
            self._delivered()
        return False

    def _estimated_yaw(self, t_us: int) -> float:
        """ArduCopter's heading estimate at ``t_us`` (its ATTITUDE_QUATERNION sample last at
        or before it): read until a later sample has arrived, so the answer does not depend
        on how fast the host delivered the stream (SITL's clock is past ``t_us`` already)."""
        give_up = time.monotonic() + SAMPLE_WAIT_S
        while not self.attitude or self.attitude[-1][0] * 1000.0 <= t_us:
            if time.monotonic() > give_up:
                raise FlightError(f"no ATTITUDE_QUATERNION from ArduCopter after "
                                  f"{t_us * 1e-6:.3f} s (streams not running?)")
            self._read(t_us)
            time.sleep(0.001)
        earlier = [r for r in self.attitude if r[0] * 1000.0 <= t_us]
        q = (earlier or self.attitude)[-1][1:5]
        return quat.to_euler_zyx(tuple(q))[2]

    def _delivered(self) -> None:
        """Wait until ArduCopter's kernel has taken every byte sent this tick (the socket's
        SIOCOUTQ, unacknowledged bytes, is 0; loopback acknowledges on arrival in the peer's
        receive queue): SITL, blocked on this tick's JSON state, then reads them in the same
        step of its loop whatever the host's load."""
        self._sent = False
        fd = self.m.port.fileno()
        buf = bytearray(4)
        give_up = time.monotonic() + SAMPLE_WAIT_S
        while True:
            fcntl.ioctl(fd, termios.TIOCOUTQ, buf)
            if not int.from_bytes(buf, sys.byteorder):
                return
            if time.monotonic() > give_up:
                raise FlightError("ArduCopter did not take the commands sent to it within "
                                  f"{SAMPLE_WAIT_S:g} s")
            time.sleep(0.0002)

    def _fail(self, reason: str) -> bool:
        self.failure = reason
        self.phase = "failed"
        return True

    def stream(self) -> dict[str, Any]:
        """The recorded streams in ``missions.vehicle_stream``'s format."""
        from missions.vehicle_stream import ESTIMATE_NAMES

        return {"attitude": self.attitude, "target": self.target,
                "estimates": {n: [] for n in ESTIMATE_NAMES}}


def ardupilot_plant_setup(mission: Any):
    """The plant for ArduCopter: its quad-X order, on the ground, 1 kHz frames, no duration
    (the ground script ends the run), plant events shifted by ``TAKEOFF_S``."""
    from plant.process.ardupilot_json import ARDUPILOT_GEOMETRY

    base = mission.plant_setup()
    shift = round(TAKEOFF_S * 1e6)
    events = tuple(dataclasses.replace(e, t_us=e.t_us + shift) for e in base.events)
    return dataclasses.replace(base, geometry=ARDUPILOT_GEOMETRY, start="ground",
                               rate_hz=1000, duration_s=None, events=events)


def _connect(url: str, sitl: ArduPilotSitl, tlog: Path):
    from pymavlink import mavutil

    give_up = time.monotonic() + CONNECT_TIMEOUT_S
    while True:
        try:
            conn = mavutil.mavlink_connection(url, source_system=255, source_component=190,
                                              retries=1)
            conn.setup_logfile(str(tlog), mode="wb")
            return conn
        except OSError as exc:
            if not sitl.alive() or time.monotonic() > give_up:
                raise SitlError(f"cannot connect to ArduCopter at {url}: {exc}\n"
                                + sitl.tail()) from None
            time.sleep(0.2)


def fly_ardupilot(mission: Any, out: Path, build_dir: str | None, progress: Any = None,
                  speedup: float = SPEEDUP) -> dict[str, Any]:
    """Fly ``mission`` with ArduCopter on the plant; writes ``plant.csv``, ``vehicle.csv``,
    ``flight.tlog``, ``dataflash.BIN``, ``arducopter.log``, ``ardupilot_flight.json`` in
    ``out`` and returns the runner's extra metrics. Raises SitlError / FlightError."""
    from missions.vehicle_stream import vehicle_log_from_stream
    from plant.physics.simulator import Simulator
    from plant.process.simulator_json import JsonPlantLoop

    build = find_build(build_dir)
    workdir = out / "ardupilot"
    if workdir.exists():
        shutil.rmtree(workdir)  # a fresh working folder per run
    sitl = ArduPilotSitl(build, workdir, speedup=speedup)
    sim = Simulator(ardupilot_plant_setup(mission))
    loop = conn = None
    t0 = time.perf_counter()
    try:
        sitl.start()
        loop = JsonPlantLoop(sim, "127.0.0.1", sitl.json_port, boot_timeout_s=60.0,
                             log_path=out / "plant.csv", progress=progress)
        conn = _connect(sitl.mavlink_url, sitl, out / "flight.tlog")
        script = GroundScript(conn, mission, progress)
        loop.on_tick = script
        if progress is not None:
            print(f"run: {mission.name}: ArduCopter SITL instance {sitl.instance} "
                  f"({sitl.mavlink_url}, JSON {loop.url}), takeoff to "
                  f"{mission.start_height_m} m, mission from {TAKEOFF_S:g} s after arming",
                  file=progress, flush=True)
        result = loop.run()
    finally:
        if conn is not None:
            conn.close()
        if loop is not None:
            loop.close()
        rc = sitl.stop()
        sim.close()
    wall = time.perf_counter() - t0
    logs = sitl.dataflash_logs()
    if logs:
        shutil.copyfile(logs[-1], out / "dataflash.BIN")
    shutil.copyfile(sitl.log_path, out / "arducopter.log")
    record = {
        "instance": sitl.instance, "exit_status": rc, "phase": script.phase,
        "failure": script.failure, "times_us": script.times_us,
        "statustext": script.statustext, "plant_ended": result.ended,
        "json_link": loop.counters.as_dict(),
    }
    (out / "ardupilot_flight.json").write_text(json.dumps(record, indent=2) + "\n",
                                               encoding="utf-8")
    if script.phase != "done":
        why = script.failure or f"the plant run ended ({result.ended}) in phase {script.phase}"
        raise FlightError(f"{mission.name}: ArduCopter: {why}\n" + sitl.tail())
    (out / "vehicle_stream.json").write_text(json.dumps(script.stream()), encoding="utf-8")
    start = script.times_us["mission_start"]
    vehicle_log_from_stream(out / "plant.csv", out / "vehicle_stream.json", mission,
                            out / "vehicle.csv", t_start_us=start,
                            t_end_us=start + round(mission.duration_s * 1e6),
                            yaw_rad=script.yaw_rad)
    return {
        "link": "ardupilot-json",
        "mode": "lockstep",
        "autopilot": "ArduCopter SITL (JSON)",
        "plant_ticks": result.ticks,
        "flight_wall_s": wall,
        "real_time_factor": result.sim_time_s / wall if wall > 0 else None,
        "ardupilot": {k: v * 1e-6 for k, v in script.times_us.items()},
        "link_counters": {"plant": loop.counters.as_dict()},
    }

"""The vehicle process: the flight core on the HIL link, hosting the ground link (glue only).

    vehicle = Vehicle(setup, "tcp:127.0.0.1:4560", arm=True, log_path="vehicle.csv")
    vehicle.run()                      # until SIGINT/SIGTERM (or ``stop()``, ``max_wall_s``)

One loop, one thread (like PX4's mc_att_control module around its AttitudeControl):

* the HIL link (``hil_bridge``): ``ControllerEnd.poll_newest`` gives each distinct
  HIL_SENSOR once, the newest of those queued when the vehicle fell behind a plant in real
  time (the older ones skipped and counted, never answered late); the core answers it with
  exactly one HIL_ACTUATOR_CONTROLS. TCP: the client dials again
  every 50 ms until the plant listens (the bridge's transport); UDP: a HEARTBEAT every
  0.5 s until sensor data flows, so the plant's server learns our address. A serial device
  (``/dev/ttyACM0,921600``) works the same way.
* With ``estimator = "truth"`` the plant is asked for HIL_STATE_QUATERNION at the tick rate
  (COMMAND_LONG SET_MESSAGE_INTERVAL), once sensor data flows.
* Signing: frames the HIL link refuses (another key, unsigned, replayed) are said on stderr
  and in a STATUSTEXT when they first come, then at most every 10 s while they continue.
* Link lost: no sensor frame for ``link_timeout_s`` (1 s) of wall time once it flowed: the
  vehicle disarms and says so (stderr and STATUSTEXT), then waits for a new plant.
* The ground link, if URLs are given: ``GroundLink(urls, vehicle=core)``, serviced once per
  loop iteration (non-blocking), closed at exit.
* The tick log (``vehicle.csv``, ``VEHICLE_LOG_COLUMNS``) through ``hil_bridge.ticklog``.
* Flying someone else's plant (``quadhil run --plant URL``), the vehicle can log what it sees
  of the plant (``truth_log_path``, ``OBSERVED_PLANT_COLUMNS``: the columns of the plant's own
  log that HIL_STATE_QUATERNION carries, asked for at the tick rate; the others NaN), write the
  link's tlog, and end after ``duration_s`` of mission time.
* The tlogs (HIL link ``tlog_path``, ground links ``api_tlog_path``) are stamped with the
  simulation time of the tick (the log's start plus ``time_usec``).
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Sequence
from typing import TextIO

from pymavlink.dialects.v20 import common as mavlink

from controller.core.flight_core import FlightCore
from controller.core.setup import VehicleSetup
from controller.core.vehicle_api import BatteryReading
from controller.core.vehicle_log import VEHICLE_LOG_COLUMNS
from controller.vehicle.ground_link_streams import local_ne_m
from hil_bridge.link import MavLink
from hil_bridge.lockstep_controller import ControllerEnd
from hil_bridge.records import ActuatorFrame
from hil_bridge.signing import RejectNotice
from hil_bridge.ticklog import TickLog
from hil_bridge.transport import open_transport, readable_now

MSG_ID_HIL_STATE_QUATERNION = 115
MAV_SEVERITY_WARNING = 4
POLL_S = 0.002  # longest wait for a sensor frame before the ground link is serviced
IDLE_POLL_S = 0.05  # without a ground link (poll returns as soon as a frame comes)
TRUTH_REQUEST_S = 1.0  # repeat the truth-stream request this often while none arrives
REJECTS_CHECK_S = 0.25  # look at the HIL link's signing rejects this often (said: 10 s at most)
_NAN = float("nan")
OBSERVED_PLANT_COLUMNS: tuple[str, ...] = (
    "t_us",
    "true_qw", "true_qx", "true_qy", "true_qz",
    "true_p_rad_s", "true_q_rad_s", "true_r_rad_s",
    "pos_n_m", "pos_e_m", "pos_d_m",
    "vel_n_m_s", "vel_e_m_s", "vel_d_m_s",
    "rotor1_rad_s", "rotor2_rad_s", "rotor3_rad_s", "rotor4_rad_s",
    "u1", "u2", "u3", "u4",
    "armed",
    "payload_kg",
    "dist_tx_N_m", "dist_ty_N_m", "dist_tz_N_m",
    "dist_fx_N", "dist_fy_N", "dist_fz_N",
)
"""The plant log's columns (``plant.physics.plant_log.PLANT_LOG_COLUMNS``, same names) as the
vehicle observes them: attitude, rates, NED position (from the first truth fix; down from the ground
altitude EST_GND_ALT) and velocity from HIL_STATE_QUATERNION, the ESC commands it sent;
rotor speeds, payload and disturbances, which no HIL message carries, are NaN."""



class Vehicle:
    """The vehicle process of one setup.

    setup : VehicleSetup; hil_url : the HIL connection string (``tcp:``, ``udpout:``,
    ``udpin:``, ``tcpin:`` or a serial device); api_urls : ground-link URLs (MAVSDK, QGC);
    arm : arm at once (it flies from its first sensor frame); log_path : tick log;
    signing_key : MAVLink 2 key of the HIL link; link_timeout_s : wall time without sensor
    frames after which the link counts as lost; out : where status lines go; spin_s : over
    UDP/TCP, poll for the next sensor frame this long before sleeping (``hil_bridge.sockets``:
    adaptive, so a plant in real time costs no spinning; 0: never).
    """

    def __init__(
        self,
        setup: VehicleSetup,
        hil_url: str,
        *,
        api_urls: Sequence[str] = (),
        arm: bool = False,
        log_path: str | os.PathLike | None = None,
        signing_key: bytes | str | None = None,
        link_timeout_s: float = 1.0,
        out: TextIO | None = None,
        spin_s: float = 0.0,
        truth_log_path: str | os.PathLike | None = None,
        tlog_path: str | os.PathLike | None = None,
        duration_s: float | None = None,
        api_tlog_path: str | os.PathLike | None = None,
    ) -> None:
        if not link_timeout_s > 0.0:
            raise ValueError(f"link_timeout_s = {link_timeout_s!r} must be > 0")
        if not spin_s >= 0.0:
            raise ValueError(f"spin_s = {spin_s!r} must be >= 0")
        if duration_s is not None and not duration_s > 0.0:
            raise ValueError(f"duration_s = {duration_s!r} must be > 0")
        self.duration_us = None if duration_s is None else round(duration_s * 1e6)
        self.out = out if out is not None else sys.stderr
        self.setup = setup
        self.core = FlightCore(setup)
        self.link_timeout_s = link_timeout_s
        self._stop = False
        self.link: MavLink | None = None
        self.ground = None
        self.log: TickLog | None = None
        self.truth_log: TickLog | None = None
        self._origin: tuple[float, float] | None = None
        self._api_tlog = api_tlog_path is not None
        try:
            self.link = MavLink(open_transport(hil_url), system_id=1, component_id=1,
                                signing=signing_key, tlog_path=tlog_path)
            self.end = ControllerEnd(self.link)
            set_spin = getattr(self.link.transport, "set_spin", None)
            if set_spin is not None and spin_s:
                set_spin(spin_s)
            if api_urls:
                from controller.vehicle.ground_link import GroundLink

                self.ground = GroundLink(
                    list(api_urls), vehicle=self.core,
                    tlog_path=None if api_tlog_path is None else str(api_tlog_path),
                )
                self.ground.hil_waiting = readable_now(self.link.transport)
            if log_path is not None:
                self.log = TickLog(log_path, VEHICLE_LOG_COLUMNS)
            if truth_log_path is not None:
                self.truth_log = TickLog(truth_log_path, OBSERVED_PLANT_COLUMNS)
        except Exception:
            self.close()
            raise
        if arm:
            self.core.arm()
        self.hil_url = hil_url
        self.links_lost = 0
        self.first_loss_in_flight_s: float | None = None
        self._last_sensor_wall: float | None = None
        self._truth_requested_wall = -1e9
        self._rejects = RejectNotice() if self.link.signing is not None else None
        self._rejects_check = 0.0

    # -- control -------------------------------------------------------------------------
    def stop(self) -> None:
        """Ask the loop to end after the current iteration (signal-safe)."""
        self._stop = True

    def say(self, text: str) -> None:
        print(f"quadhil vehicle: {text}", file=self.out, flush=True)

    def status(self, text: str) -> None:
        """A status line on stderr and, with a ground link, a STATUSTEXT warning."""
        self.say(text)
        if self.ground is not None:
            self.ground.status_text(MAV_SEVERITY_WARNING, text)

    # -- the loop ------------------------------------------------------------------------
    def run(self, *, max_wall_s: float | None = None, max_ticks: int | None = None) -> int:
        """Fly until stopped; 0 on a clean stop. ``max_wall_s`` / ``max_ticks`` end the loop
        (tests, batch runs)."""
        core, end, ground, log = self.core, self.end, self.ground, self.log
        log_append = log.append if log is not None else None
        start = time.monotonic()
        ticks = 0
        self.say(f"on {self.hil_url} ({self.setup.estimator} estimator, geometry "
                 f"{self.setup.geometry}, {self.setup.rate_hz} Hz)"
                 + (", armed" if core.armed else ", disarmed until armed"))
        wait = POLL_S if ground is not None else IDLE_POLL_S
        logged = self.link.tlog is not None or self._api_tlog
        while not self._stop:
            sensor = end.poll_newest(wait)
            now = time.monotonic()
            if end.other_messages:
                self._other_messages()
            if sensor is not None:
                act = core.tick(sensor, end.latest_truth, end.latest_gps, log_append)
                if logged:  # the tlogs' simulation clock
                    self.link.log_time_us(sensor.t_us)
                    if ground is not None:
                        ground.log_time_us(sensor.t_us)
                end.answer(act)
                if self._last_sensor_wall is None:
                    self.say(f"sensor data flowing (first frame at {sensor.t_us} µs)")
                self._last_sensor_wall = now
                ticks += 1
                if self.setup.estimator == "truth" or self.truth_log is not None:
                    self._want_truth(now, sensor.t_us)
                if self.truth_log is not None:
                    self._log_truth(sensor.t_us, act)
                if (self.duration_us is not None and core.t_start_us is not None
                        and core.t_us - core.t_start_us + core.dt_us >= self.duration_us):
                    # the tick just flown ends the mission (ticks 0 .. N-1 fly N ticks)
                    self.say(f"mission time {self.duration_us * 1e-6:g} s flown, stopping")
                    break
            elif (self._last_sensor_wall is not None
                  and now - self._last_sensor_wall > self.link_timeout_s):
                flying = core.t_start_us is not None
                self._link_lost(now)
                if flying and self.duration_us is not None:
                    self.say("the mission cannot be completed without the plant")
                    return 1
            if self._rejects is not None and now >= self._rejects_check:
                self._rejects_check = now + REJECTS_CHECK_S
                text = self._rejects.due(self.link.counters, now)
                if text is not None:
                    self.status(f"HIL link: {text}")
            if ground is not None:
                ground.service(now)
            if max_ticks is not None and ticks >= max_ticks:
                break
            if max_wall_s is not None and now - start >= max_wall_s:
                break
        return 0

    def _other_messages(self) -> None:
        """The plant's non-HIL messages: BATTERY_STATUS (its power module) feeds the core's
        battery reading; the rest (COMMAND_ACKs of our requests ...) need nothing."""
        queue = self.end.other_messages
        while queue:
            msg = queue.popleft()
            if msg.get_type() == "BATTERY_STATUS" and msg.voltages[0] != 65535:
                self.core.set_battery(BatteryReading(
                    msg.voltages[0] * 1e-3, msg.current_battery * 1e-2,
                    float(msg.current_consumed), msg.battery_remaining * 1e-2,
                    self.core.t_us,
                ))

    def _want_truth(self, now: float, t_us: int) -> None:
        truth = self.end.latest_truth
        if truth is not None and t_us - truth.t_us <= 2 * self.core.dt_us:
            return
        if now - self._truth_requested_wall < TRUTH_REQUEST_S:
            return
        self._truth_requested_wall = now
        self.link.send(mavlink.MAVLink_command_long_message(
            1, 200, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, MSG_ID_HIL_STATE_QUATERNION,
            self.core.dt_us, 0, 0, 0, 0, 0,
        ))

    def _log_truth(self, t_us: int, act: ActuatorFrame) -> None:
        """One OBSERVED_PLANT_COLUMNS row: the latest truth frame (NaN before the first)."""
        tr = self.end.latest_truth
        c = act.controls
        armed = 1 if act.mode & 128 else 0
        if tr is None:
            row = (t_us, *(_NAN,) * 13, *(_NAN,) * 4, c[0], c[1], c[2], c[3], armed,
                   *(_NAN,) * 7)
        else:
            if self._origin is None:
                self._origin = (tr.lat_deg, tr.lon_deg)
            lat0, lon0 = self._origin
            n, e = local_ne_m(tr.lat_deg, tr.lon_deg, lat0, lon0)
            d = -(tr.alt_m - self.core.params.get("EST_GND_ALT"))
            q, w, v = tr.q_NB, tr.omega_B_rad_s, tr.vel_N_m_s
            row = (t_us, q[0], q[1], q[2], q[3], w[0], w[1], w[2], n, e, d, v[0], v[1], v[2],
                   *(_NAN,) * 4, c[0], c[1], c[2], c[3], armed, *(_NAN,) * 7)
        self.truth_log.append(row)

    def _link_lost(self, now: float) -> None:
        core = self.core
        if core.t_start_us is not None and self.first_loss_in_flight_s is None:
            self.first_loss_in_flight_s = (core.t_us - core.t_start_us) * 1e-6
        self.links_lost += 1
        self._last_sensor_wall = None
        if self.core.armed:
            self.core.disarm()
            self.status(f"HIL link lost (no HIL_SENSOR for {self.link_timeout_s:g} s), "
                        "disarmed")
        else:
            self.status(f"HIL link lost (no HIL_SENSOR for {self.link_timeout_s:g} s)")

    # -- teardown ------------------------------------------------------------------------
    def close(self) -> None:
        for part in (self.log, self.truth_log, self.ground, self.link):
            if part is not None:
                try:
                    part.close()
                except Exception as exc:  # closing the rest matters more than this one
                    print(f"quadhil vehicle: closing {type(part).__name__}: {exc}",
                          file=self.out)
        self.log = self.truth_log = self.ground = self.link = None

    def __enter__(self) -> Vehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def install_signal_handlers(vehicle: Vehicle) -> None:
    """SIGINT / SIGTERM end the loop cleanly (logs flushed, links closed)."""

    def handler(signum, frame):
        vehicle.stop()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)

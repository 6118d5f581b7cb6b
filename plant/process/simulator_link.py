"""The plant process loop: a ``Simulator`` served over the HIL link (DESIGN §2, architecture
§3-4), in lockstep or in real time.

    loop = PlantLoop(Simulator(setup), MavLink(open_transport(url), 1, 200), policy="px4")
    result = loop.run()                    # blocking: wait for the peer, boot, fly, stop

Lockstep: until the first actuator frame the frames are sent on the wall clock with the
vehicle held still (``SimulatorEnd.boot``: strict re-sends tick 0, px4 lets held ticks run
at ``rate_hz``); then exactly one tick per reply. ``strict`` stops with ``LockstepTimeout``
naming the tick when a reply does not come within ``reply_timeout_s``; ``px4`` holds the
last command after ``hold_timeout_s`` (Gazebo's 10 ms), so a slow or silent autopilot never
deadlocks the plant; over UDP/TCP the wait for each reply spins for up to ``spin_s`` before
sleeping (``hil_bridge.sockets``). Real time (``hil_bridge.realtime.RealtimeSimulatorEnd``):
ticks are paced on the wall clock, each tick is simulated with the latest actuator frame
received before its frames went out (zero-order hold), late and missing replies are counted,
and after ``link_loss_s`` of silence the rotors are stopped (a ``link lost`` line is
printed).

Single-threaded runs over the in-memory link interleave both ends by hand:
``loop.send()`` (this tick's frames), the vehicle answers, ``loop.receive(0)`` (apply it);
``plant.process.memory_flight.run_memory`` does exactly that with a Python callable as the
vehicle.

``COMMAND_LONG`` SET_MESSAGE_INTERVAL (511) for HIL_STATE_QUATERNION (115) or HIL_GPS
(113) changes that stream's rate and is acknowledged; other commands are acknowledged as
unsupported. The ``plant.csv`` log (``PLANT_LOG_COLUMNS``) gets one row per simulated
lockstep tick, boot ticks excluded.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any, TextIO

from hil_bridge.link import MavLink
from hil_bridge.lockstep import SimulatorEnd
from hil_bridge.records import ActuatorFrame, GpsFrame, GroundTruthFrame, SensorFrame
from hil_bridge.ticklog import TickLog
from plant.physics.plant_log import PLANT_LOG_COLUMNS
from plant.physics.simulator import Simulator
from plant.process.plant_messages import (
    HEARTBEAT_PERIOD_US,
    PLANT_HEARTBEAT,
    answer_command,
    battery_status,
)
from plant.process.plant_run import MODES, PlantRunError, PlantRunResult

AIRBORNE_M, GROUND_M = 0.2, 0.1  # missions.verdict.VerdictLimits' airborne_m and ground_m
_SLICE_S = 0.05


def _first_armed(*t_us: int | None) -> int | None:
    """The ``time_usec`` the vehicle's first armed reply answered: the earliest of the one
    applied and those that were not (real time on a loaded host: a reply that came too late,
    or one a later reply superseded before its tick); None when none came."""
    known = [t for t in t_us if t is not None]
    return min(known) if known else None


class PlantLoop:
    """One flight of ``sim`` over ``link``.

    sim : the simulator (its setup gives rate, duration and events).
    link : ``hil_bridge.MavLink`` on the plant's transport (sysid 1, compid 200).
    mode : "lockstep" or "realtime".
    policy : "strict" or "px4" (lockstep wait policy; px4 also lets the boot clock run).
    reply_timeout_s, hold_timeout_s : see the module docstring.
    boot_timeout_s : give up when no peer / no first reply comes within this wall time.
    link_loss_s : real time: silence after which the rotors are stopped.
    log_path : write ``plant.csv`` here (None: no log).
    progress : stream for progress lines (None: quiet).
    spin_s : lockstep, a socket transport: poll for the reply for up to this long before
        sleeping (``hil_bridge.sockets``; 0: never spin).
    on_tick : lockstep, called after each simulated tick (a script running in simulation
        time, e.g. set points to a real autopilot); returning True ends the run ("stopped").
    """

    def __init__(
        self,
        sim: Simulator,
        link: MavLink,
        *,
        mode: str = "lockstep",
        policy: str = "strict",
        reply_timeout_s: float = 2.0,
        hold_timeout_s: float = 0.01,
        boot_timeout_s: float = 60.0,
        link_loss_s: float = 0.5,
        log_path: str | os.PathLike | None = None,
        progress: TextIO | None = None,
        spin_s: float = 0.0,
        on_tick: Callable[[], bool] | None = None,
    ):
        if mode not in MODES:
            raise ValueError(f"mode = {mode!r}; allowed: {', '.join(MODES)}")
        if not link_loss_s > 0:
            raise ValueError(f"link_loss_s = {link_loss_s!r} must be > 0")
        if not spin_s >= 0:
            raise ValueError(f"spin_s = {spin_s!r} must be >= 0")
        self.spin_s = spin_s
        self.on_tick = on_tick
        self.sim = sim
        self.link = link
        self.mode = mode
        self.policy = policy
        self.end = SimulatorEnd(link, policy, reply_timeout_s, hold_timeout_s)
        self.boot_timeout_s = boot_timeout_s
        self.link_loss_s = link_loss_s
        self.log = TickLog(log_path, PLANT_LOG_COLUMNS) if log_path is not None else None
        self.progress = progress
        self.ticks = 0
        self.boot_ticks = 0
        self.link_losses = 0
        self.message_intervals: dict[int, int] = {}
        self.realtime_stats: Any = None  # RealtimeStats of a real-time run
        self.first_link_loss_s: float | None = None
        self.ground_hit: tuple[float, float] | None = None
        self._airborne = False
        self._queue = self.end.other_messages  # where non-HIL messages arrive
        self._rt_armed_t_us: int | None = None  # real time: the earliest armed reply
        self._next_heartbeat_us = 0
        self._last_tick_us: int | None = None  # t_us of the flight's last tick, once known
        self._gui = sim.world.gui
        self._t0_wall = time.perf_counter()
        self._next_progress = self._t0_wall + 2.0

    # -- frames out, messages in -----------------------------------------------------------
    def _outgoing(self) -> tuple[SensorFrame, tuple[GpsFrame | GroundTruthFrame, ...]]:
        sensor, gps, truth = self.sim.frames()
        battery = self.sim.battery_sample
        if self._last_tick_us is None and self.sim.t_start_us is not None:
            self._last_tick_us = self._flight_end_us(self.sim)
        if sensor.t_us == self._last_tick_us:
            self._next_heartbeat_us = 0  # the flight's last tick: its end is in the tlog too
        if battery is not None or sensor.t_us >= self._next_heartbeat_us:
            # 10 Hz: a power module's BATTERY_STATUS; 1 Hz of simulation time: a HEARTBEAT,
            # so that the HIL tlog's tools (mavsummarize) see the flight from end to end
            extras = [x for x in (gps, truth) if x is not None]
            if battery is not None:
                extras.append(battery_status(battery))
            if sensor.t_us >= self._next_heartbeat_us:
                self._next_heartbeat_us = sensor.t_us + HEARTBEAT_PERIOD_US
                extras.append(PLANT_HEARTBEAT)
            return sensor, tuple(extras)
        if gps is None:
            return sensor, (() if truth is None else (truth,))
        return sensor, ((gps,) if truth is None else (gps, truth))

    @staticmethod
    def _flight_end_us(sim: Simulator) -> int:
        """t_us of the last tick of a flight started at ``sim.t_start_us`` (-1: no end)."""
        end = sim.setup.duration_us
        return -1 if end is None else sim.t_start_us + end - sim.dt_us

    def service_messages(self) -> None:
        """Handle the non-HIL messages received so far (SET_MESSAGE_INTERVAL ...)."""
        queue = self._queue
        while queue:
            msg = queue.popleft()
            if msg.get_type() == "COMMAND_LONG":
                self.link.send(answer_command(self.sim, msg, self.message_intervals))

    # -- the interleaved single-thread API -------------------------------------------------
    def send(self) -> bool:
        """Send this tick's frames (and handle messages received so far)."""
        if self._queue:
            self.service_messages()
        sensor, extras = self._outgoing()
        return self.end.send_tick(sensor, extras)

    def receive(self, timeout_s: float = 0.0) -> bool:
        """Apply the reply to this tick if it came within ``timeout_s``; True if it did."""
        act = self.end.poll_reply(timeout_s)
        if act is None:
            return False
        self.apply(act)
        return True

    def apply(self, act: ActuatorFrame | None) -> None:
        """Simulate the current tick with ``act`` (None: no command, rotors stopped)."""
        self.sim.advance(act)
        self.ticks += 1
        if self.log is not None:
            self.log.append(self.sim.truth_row())
        if not self.ticks & 15:
            self._watch_ground()
            if self._gui:
                self.sim.world.follow_camera(self.sim.state.p_N_m)

    def _watch_ground(self) -> None:
        """Note the first time the vehicle is back on the ground after having flown."""
        h = -self.sim.state.p_N_m[2]
        if h >= AIRBORNE_M:
            self._airborne = True
        elif self._airborne and h < GROUND_M and self.ground_hit is None:
            mt = self.sim.mission_time_us
            self.ground_hit = ((mt or 0) * 1e-6, h)

    @property
    def done(self) -> bool:
        return self.sim.finished

    # -- blocking runs ---------------------------------------------------------------------
    def run(self, max_ticks: int | None = None) -> PlantRunResult:
        """Serve the whole flight; returns how it ended (raises ``LockstepTimeout`` in strict
        lockstep, ``PlantRunError`` if no peer came or it left before the flight ended)."""
        self._t0_wall = time.perf_counter()
        self._next_progress = self._t0_wall + 2.0
        try:
            self._wait_for_peer()
            self._t0_wall = time.perf_counter()  # wall time and real-time factor from here
            self._next_progress = self._t0_wall + 2.0
            if self.mode == "lockstep":
                set_spin = getattr(self.link.transport, "set_spin", None)
                if set_spin is not None and self.spin_s:
                    set_spin(self.spin_s)  # adaptive: off by itself while replies are slow
                ended = self._run_lockstep(max_ticks)
            else:
                ended = self._run_realtime(max_ticks)
            result = self.result(ended)  # the flight's wall time, before the log is written
        finally:
            self.close_log()
        if ended == "peer_lost" and self.sim.setup.duration_s is not None:
            raise PlantRunError(
                f"plant: the HIL peer left after tick {self.ticks} (sim t "
                f"{self.sim.t_us * 1e-6:.3f} s, time_usec {self.sim.t_us}) before the end of the "
                f"mission ({self.sim.setup.duration_s} s)\n"
                + self.link.counters.snapshot().format(self.link.transport.url)
            )
        return result

    def result(self, ended: str) -> PlantRunResult:
        sim = self.sim
        flight = 0 if sim.t_start_us is None else (sim.t_us - sim.t_start_us) // sim.dt_us
        return PlantRunResult(
            ended=ended,
            ticks=self.ticks,
            boot_ticks=self.boot_ticks,
            flight_ticks=flight,
            sim_time_s=sim.t_us * 1e-6,
            wall_time_s=time.perf_counter() - self._t0_wall,
            invalid_commands=sim.rotors.invalid_commands,
            link_losses=self.link_losses,
            counters=self.link.counters.snapshot(),
            realtime=self.realtime_stats,
            first_link_loss_s=self.first_link_loss_s,
            ground_hit=self.ground_hit,
            mission_time_s=None if sim.mission_time_us is None else sim.mission_time_us * 1e-6,
            armed_reply_t_us=_first_armed(
                sim.armed_reply_t_us, self.end.first_stale_armed_t_us, self._rt_armed_t_us),
        )

    def close_log(self) -> None:
        if self.log is not None:
            self.log.close()

    def _say(self, text: str) -> None:
        if self.progress is not None:
            print(text, file=self.progress, flush=True)

    def _progress(self) -> None:
        now = time.perf_counter()
        if self.progress is None or now < self._next_progress:
            return
        self._next_progress = now + 2.0
        sim = self.sim
        mt = sim.mission_time_us
        rtf = sim.t_us * 1e-6 / (now - self._t0_wall)
        where = "waiting for arming" if mt is None else f"mission t {mt * 1e-6:8.2f} s"
        self._say(f"plant: {where}, sim t {sim.t_us * 1e-6:8.2f} s, {self.ticks} ticks, "
                  f"{rtf:5.2f}x real time")

    def _wait_for_peer(self) -> None:
        transport = self.link.transport
        if getattr(transport, "peer", None) is not None:
            return
        bound = getattr(transport, "local_address", None)
        where = f" (listening on {bound[0]}:{bound[1]})" if bound else ""
        self._say(f"plant: waiting for the HIL peer on {transport.url}{where} ...")
        give_up = time.perf_counter() + self.boot_timeout_s
        while transport.peer is None:
            if time.perf_counter() > give_up:
                raise PlantRunError(
                    f"plant: no HIL peer on {transport.url} within {self.boot_timeout_s} s"
                )
            self.end.poll_reply(_SLICE_S)  # accepts / reads; routes HEARTBEAT etc.
        self._say(f"plant: HIL peer {transport.peer} on {transport.url}")

    def _boot_frames(self, k: int):
        if k > 0:
            self.sim.advance_held()
            self.boot_ticks += 1
        if self._queue:
            self.service_messages()
        return self._outgoing()

    def _run_lockstep(self, max_ticks: int | None) -> str:
        end = self.end
        sim = self.sim
        first = end.boot(self._boot_frames, rate_hz=sim.setup.rate_hz,
                         timeout_s=self.boot_timeout_s)
        self.apply(first)
        link = self.link
        generation = link.generation
        on_tick = self.on_tick
        while True:
            if on_tick is not None and on_tick():
                return "stopped"
            if sim.finished:
                return "duration"
            if max_ticks is not None and self.ticks >= max_ticks:
                return "ticks"
            if end.peer_lost:
                return "peer_lost"
            self.send()
            act = end.wait_reply()
            if act is None:
                return "peer_lost"
            if link.generation != generation:
                raise PlantRunError(
                    f"plant: a new HIL peer {link.transport.peer} took over after tick "
                    f"{self.ticks} (sim t {sim.t_us * 1e-6:.3f} s): a lockstep flight cannot "
                    "go on with another vehicle")
            self.apply(act)
            if not self.ticks & 255:
                self._progress()

    def _link_lost(self) -> None:
        sim = self.sim
        if self.first_link_loss_s is None and sim.mission_time_us is not None:
            self.first_link_loss_s = sim.mission_time_us * 1e-6
        self._say(f"plant: link lost at sim t {sim.t_us * 1e-6:.3f} s (no actuator frame for "
                  f"{self.link_loss_s} s): rotors stopped")

    def _run_realtime(self, max_ticks: int | None) -> str:
        """Wall-clock ticks through ``RealtimeSimulatorEnd``: each tick's frames go out at
        its deadline and the tick is simulated at once with the latest command received
        before it (causal zero-order hold); held still until the first command; rotors
        stopped while the link is lost."""
        from hil_bridge.realtime import RealtimeSimulatorEnd

        sim = self.sim
        rt = RealtimeSimulatorEnd(
            self.link, sim.setup.rate_hz, policy=self.policy,
            silence_timeout_s=self.link_loss_s,
            on_link_lost=self._link_lost,
            on_link_restored=lambda: self._say(
                f"plant: link back at sim t {sim.t_us * 1e-6:.3f} s"),
        )
        rt.other_messages.extend(self.end.other_messages)  # heard while waiting for the peer
        self.end.other_messages.clear()
        self._queue = rt.other_messages
        rt.start()
        try:
            while True:
                if sim.finished:
                    return "duration"
                if max_ticks is not None and self.ticks >= max_ticks:
                    return "ticks"
                if rt.latest is not None and self.link.peer_lost:
                    return "peer_lost"
                if self._queue:
                    self.service_messages()
                sensor, extras = self._outgoing()
                act = rt.step(sensor, extras)
                if rt.latest is None:
                    sim.advance_held()  # boot: held still until the first actuator frame
                    self.boot_ticks += 1
                    if time.perf_counter() - self._t0_wall > self.boot_timeout_s:
                        raise PlantRunError(
                            f"plant: no HIL_ACTUATOR_CONTROLS within {self.boot_timeout_s} s "
                            f"({self.boot_ticks} held ticks sent)\n"
                            + self.link.counters.snapshot().format(self.link.transport.url)
                        )
                    continue
                self.apply(act)  # None while the link is lost: rotors stopped
                if not self.ticks & 255:
                    self._progress()
        finally:
            stats = rt.finish()
            self.link_losses = stats.link_losses
            self.realtime_stats = stats
            self._rt_armed_t_us = rt.first_armed_t_us

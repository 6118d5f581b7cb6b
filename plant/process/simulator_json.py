"""The plant served over ArduPilot's JSON physics link (``quadhil plant --hil
json:127.0.0.1:9002``): ArduPilot SITL started with ``--model JSON:127.0.0.1`` flies it.

    loop = JsonPlantLoop(Simulator(setup), "127.0.0.1", 9002, log_path="plant.csv")
    result = loop.run()            # blocking: wait for SITL's first packet, fly, stop

ArduPilot is the one that waits here: each physics frame SITL sends a servo packet and blocks
until one JSON state answers it (``SIM_JSON.cpp`` ``update``: ``output_servos`` then
``recv_fdm``), so the pair runs in lockstep with the plant setting the pace. Per packet
(``plant.process.ardupilot_json`` has the protocol facts): a new frame count is stepped once — PWM
-> u (``PwmMap``), ``Simulator.advance`` for one tick of the plant's rate (the same events
and sensor noise as over the MAVLink HIL link), then the hook, then the answer: the noisy
IMU (gyro, specific force) and the true pose and velocity at the new tick; a repeated count
gets the last answer again (no second step); bad input is counted by kind and skipped. The
peer is the address of the first valid packet (the readme: "reply to the IP and port the
messages were received from"); datagrams from elsewhere are counted and dropped.

``on_tick(sim) -> bool`` runs after each stepped frame and before its answer, while SITL
waits for it: what it sends SITL (a MAVLink command) is in SITL's socket before SITL's next
step, so a ground script driven by it acts at a tick fixed by the simulation, not by the
host's speed. Returning True ends the run.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from typing import TextIO

from hil_bridge.records import ACTUATOR_FLAG_LOCKSTEP, MODE_FLAG_SAFETY_ARMED, ActuatorFrame
from hil_bridge.ticklog import TickLog
from plant.physics.plant_log import PLANT_LOG_COLUMNS
from plant.physics.simulator import Simulator
from plant.process.ardupilot_json import (
    BACKWARDS,
    NEW,
    BadInput,
    FrameSequence,
    JsonLinkCounters,
    PwmMap,
    decode_servo_packet,
    encode_state,
)
from plant.process.plant_run import PlantRunError, PlantRunResult

JSON_PORT = 9002
_ZEROS12 = (0.0,) * 12
_RECV_SLICE_S = 0.1  # SIM_JSON.cpp's own UDP_TIMEOUT_MS


def parse_json_url(url: str) -> tuple[str, int]:
    """``json:HOST[:PORT]`` -> (host, port); port 9002 (SIM_JSON.h ``control_port``) when left
    out. Raises ValueError naming the URL."""
    if not url.startswith("json:"):
        raise ValueError(f"{url!r}: not a json:HOST[:PORT] URL")
    rest = url[5:]
    host, _, port = rest.partition(":")
    if not host:
        raise ValueError(f"{url!r}: no host (json:127.0.0.1:9002)")
    try:
        p = int(port) if port else JSON_PORT
    except ValueError:
        raise ValueError(f"{url!r}: port {port!r} is not a number") from None
    if not 0 <= p <= 65535:
        raise ValueError(f"{url!r}: port {p} outside 0..65535")
    return host, p


class JsonPlantLoop:
    """One flight of ``sim`` for an ArduPilot SITL on the JSON link.

    sim : the simulator (start it on the ground: ArduCopter takes off itself).
    host, port : where to listen (UDP); port 0 picks a free one (``self.port``).
    pwm : the PWM -> u map (MOT_PWM_MIN/MAX and motor channels).
    boot_timeout_s : give up when no servo packet comes within this wall time.
    peer_timeout_s : after the first packet, end the run ("peer_lost") after this much
        silence (SITL re-sends its packet every second while it waits, so silence means it
        has gone).
    log_path : ``plant.csv`` (``PLANT_LOG_COLUMNS``), one row per stepped frame.
    on_tick : see the module docstring.
    """

    def __init__(
        self,
        sim: Simulator,
        host: str = "127.0.0.1",
        port: int = JSON_PORT,
        *,
        pwm: PwmMap | None = None,
        boot_timeout_s: float = 120.0,
        peer_timeout_s: float = 5.0,
        log_path: str | os.PathLike | None = None,
        progress: TextIO | None = None,
        on_tick: Callable[[Simulator], bool] | None = None,
    ):
        self.sim = sim
        self.pwm = pwm or PwmMap()
        self.boot_timeout_s = boot_timeout_s
        self.peer_timeout_s = peer_timeout_s
        self.progress = progress
        self.on_tick = on_tick
        self.counters = JsonLinkCounters()
        self.frames = FrameSequence()
        self.peer: tuple[str, int] | None = None
        self.ticks = 0
        self.stopped = False
        self._reply = b""
        self._warned_rate = False
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError:
            self.sock.close()
            raise
        self.host, self.port = self.sock.getsockname()[:2]
        self.url = f"json:{self.host}:{self.port}"
        self.log = TickLog(log_path, PLANT_LOG_COLUMNS) if log_path is not None else None
        self._t0_wall = time.perf_counter()

    # -- one datagram --------------------------------------------------------------------
    def handle(self, data: bytes, addr: tuple[str, int]) -> bytes | None:
        """Count, check and (for a new frame) step one datagram; returns the answer to send
        to ``addr`` (None: nothing, the datagram was bad or from another sender)."""
        c = self.counters
        if self.peer is not None and addr != self.peer:
            c.count_bad("foreign_sender", f"datagram from {addr[0]}:{addr[1]}, the peer is "
                        f"{self.peer[0]}:{self.peer[1]}")
            return None
        try:
            pkt = decode_servo_packet(data)
        except BadInput as exc:
            c.count_bad(exc.kind, str(exc))
            return None
        kind = self.frames.classify(pkt.frame_count)
        if kind == BACKWARDS:
            c.count_bad("frame_count_backwards", f"frame count {pkt.frame_count} after "
                        f"{self.frames.last} (SITL restarted? this plant flies one flight)")
            return None
        if self.peer is None:
            self.peer = addr
            self._say(f"plant: ArduPilot SITL at {addr[0]}:{addr[1]} ({len(pkt.pwm_us)} "
                      f"channels, {pkt.frame_rate_hz} Hz frames)")
        c.packets_in += 1
        if kind != NEW:
            c.repeats += 1
            return self._reply
        c.skipped = self.frames.skipped
        sim = self.sim
        if pkt.frame_rate_hz != sim.setup.rate_hz:
            c.rate_mismatch += 1
            if not self._warned_rate:
                self._warned_rate = True
                self._say(f"plant: SITL asks for {pkt.frame_rate_hz} Hz frames, the plant "
                          f"steps {sim.setup.rate_hz} Hz (set SIM_RATE_HZ {sim.setup.rate_hz})")
        u, armed = self.pwm.commands(pkt.pwm_us)
        sim.advance(ActuatorFrame(sim.t_us, u + _ZEROS12,
                                  MODE_FLAG_SAFETY_ARMED if armed else 0,
                                  ACTUATOR_FLAG_LOCKSTEP))
        self.ticks += 1
        if self.log is not None:
            self.log.append(sim.truth_row())
        if self.on_tick is not None and self.on_tick(sim):
            self.stopped = True
        sensor = sim.frames()[0]
        st = sim.state
        self._reply = encode_state(sim.t_us, sensor.gyro_B_rad_s, sensor.accel_B_m_s2,
                                   st.p_N_m, st.v_N_m_s, st.q_NB)
        return self._reply

    # -- the blocking run ----------------------------------------------------------------
    def run(self, max_ticks: int | None = None) -> PlantRunResult:
        """Serve until the mission's duration, ``max_ticks``, the hook's stop or the peer's
        silence; raises ``PlantRunError`` when no packet comes within ``boot_timeout_s``."""
        sock = self.sock
        sim = self.sim
        self._say(f"plant: waiting for ArduPilot SITL on {self.url} (UDP) ...")
        self._t0_wall = time.perf_counter()
        give_up = self._t0_wall + self.boot_timeout_s
        last_heard = None
        next_progress = self._t0_wall + 2.0
        ended = "peer_lost"
        sock.settimeout(_RECV_SLICE_S)
        try:
            while True:
                if sim.finished:
                    ended = "duration"
                    break
                if self.stopped:
                    ended = "stopped"
                    break
                if max_ticks is not None and self.ticks >= max_ticks:
                    ended = "ticks"
                    break
                try:
                    data, addr = sock.recvfrom(256)
                except TimeoutError:
                    now = time.perf_counter()
                    if last_heard is None and now > give_up:
                        raise PlantRunError(f"plant: no servo packet on {self.url} within "
                                            f"{self.boot_timeout_s} s\n"
                                            + self.counters.format(self.url)) from None
                    if last_heard is not None and now - last_heard > self.peer_timeout_s:
                        break
                    continue
                reply = self.handle(data, addr)
                if reply is None:
                    continue
                last_heard = time.perf_counter()
                sock.sendto(reply, addr)
                self.counters.states_out += 1
                if self.progress is not None and not self.ticks & 255 and \
                        last_heard > next_progress:
                    next_progress = last_heard + 2.0
                    self._progress(last_heard)
        finally:
            self.close_log()
        return self.result(ended)

    def result(self, ended: str) -> PlantRunResult:
        sim = self.sim
        flight = 0 if sim.t_start_us is None else (sim.t_us - sim.t_start_us) // sim.dt_us
        return PlantRunResult(
            ended=ended, ticks=self.ticks, boot_ticks=0, flight_ticks=flight,
            sim_time_s=sim.t_us * 1e-6, wall_time_s=time.perf_counter() - self._t0_wall,
            invalid_commands=sim.rotors.invalid_commands, link_losses=0,
            counters=self.counters,
        )

    def close_log(self) -> None:
        if self.log is not None:
            self.log.close()

    def close(self) -> None:
        self.close_log()
        self.sock.close()

    def _say(self, text: str) -> None:
        if self.progress is not None:
            print(text, file=self.progress, flush=True)

    def _progress(self, now: float) -> None:
        sim = self.sim
        mt = sim.mission_time_us
        where = "waiting for arming" if mt is None else f"mission t {mt * 1e-6:8.2f} s"
        self._say(f"plant: {where}, sim t {sim.t_us * 1e-6:8.2f} s, {self.ticks} ticks, "
                  f"{sim.t_us * 1e-6 / (now - self._t0_wall):5.2f}x real time")

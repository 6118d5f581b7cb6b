"""A stand-in for PX4's ``simulator_mavlink`` (what a real PX4 SITL does on the HIL link,
``notes/hil_protocol.md`` §1 and §7), written on raw sockets and pymavlink only, so that it
checks the plant's bytes independently of ``hil_bridge``.

It dials the simulator as a TCP client (retrying), sends one HEARTBEAT (autopilot PX4) and
one COMMAND_LONG SET_MESSAGE_INTERVAL asking for HIL_STATE_QUATERNION every 5000 µs, then
answers HIL_SENSOR frames with HIL_ACTUATOR_CONTROLS (mode 129 armed, flags 1 lockstep).
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink


@dataclass
class Seen:
    sensors: list = field(default_factory=list)  # HIL_SENSOR messages, in order
    gps: list = field(default_factory=list)
    truth: list = field(default_factory=list)
    acks: list = field(default_factory=list)
    other: list = field(default_factory=list)
    answered: int = 0


class FakePx4:
    def __init__(self, port: int, *, connect_timeout_s: float = 20.0):
        deadline = time.monotonic() + connect_timeout_s
        while True:
            try:
                self.sock = socket.create_connection(("127.0.0.1", port), timeout=1.0)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.seen = Seen()

    def send(self, msg) -> None:
        self.sock.sendall(msg.pack(self.mav))

    def hello(self) -> None:
        self.send(mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, mavlink.MAV_STATE_BOOT, 3))
        self.send(mavlink.MAVLink_command_long_message(
            1, 200, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 115, 5000, 0, 0, 0, 0, 0))

    def messages(self, timeout_s: float) -> list:
        self.sock.settimeout(timeout_s)
        try:
            data = self.sock.recv(65536)
        except TimeoutError:
            return []
        if not data:
            raise ConnectionError("simulator closed the connection")
        return self.mav.parse_buffer(data) or []

    def fly(self, *, answer_until: int, motor: float = 0.0, stop_after_s: float = 10.0,
            mode: int = 129, silent_first_s: float = 0.0) -> Seen:
        """Answer the first ``answer_until`` HIL_SENSOR frames, then only listen; stop when
        the simulator closes or after ``stop_after_s``. During the first ``silent_first_s``
        nothing is answered (an autopilot still booting)."""
        s = self.seen
        start = time.monotonic()
        end = start + stop_after_s
        controls = [motor] * 4 + [0.0] * 12
        try:
            while time.monotonic() < end:
                for m in self.messages(0.5):
                    kind = m.get_type()
                    if kind == "HIL_SENSOR":
                        s.sensors.append(m)
                        if time.monotonic() - start < silent_first_s:
                            continue
                        if s.answered < answer_until:
                            self.send(mavlink.MAVLink_hil_actuator_controls_message(
                                m.time_usec, controls, mode, 1))
                            s.answered += 1
                    elif kind == "HIL_GPS":
                        s.gps.append(m)
                    elif kind == "HIL_STATE_QUATERNION":
                        s.truth.append(m)
                    elif kind == "COMMAND_ACK":
                        s.acks.append(m)
                    else:
                        s.other.append(m)
        except ConnectionError:
            pass
        return s

    def close(self) -> None:
        self.sock.close()

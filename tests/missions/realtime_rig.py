"""Real-time flights of our plant and vehicle as two processes over UDP, and a flood from a
third process: what the reliability tests share.

``fly(tmp, name, mission_text, during=...)`` starts ``quadhil plant`` (udpin, real time) and
``quadhil vehicle`` (udpout, armed), real-time ones at ``FLIGHT_NICE`` where permitted,
calls ``during(plant_port, vehicle)`` once the plant has its peer, waits for the end, and
returns the flight (``Flight``: telemetry, the plant's summary, both outputs). Every process
is stopped in a ``finally``.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hil_bridge.ticklog import write_csv
from missions.attitude_arrays import angle_between_deg
from missions.metrics import Telemetry
from missions.telemetry import TELEMETRY_COLUMNS, join_logs

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, MAVLINK20="1", PYTHONUNBUFFERED="1")


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


FLIGHT_NICE = -10  # plant and vehicle ahead of the host's other work (where permitted)


def _flight_priority() -> None:
    """In the child before exec: a real-time flight's processes run ahead of the host's
    other work, as on a HIL rig (needs CAP_SYS_NICE, e.g. root as in CI; else unchanged)."""
    with contextlib.suppress(OSError):
        os.nice(FLIGHT_NICE)


class Proc:
    """A child process whose stderr lines are collected by a thread; ``priority``: run it
    at ``FLIGHT_NICE`` where permitted."""

    def __init__(self, *args: str, stdout: Any = subprocess.DEVNULL, priority: bool = False):
        self.popen = subprocess.Popen(
            [sys.executable, "-m", "missions.cli", *args],
            cwd=ROOT,
            env=ENV,
            stdout=stdout,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=_flight_priority if priority else None,
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(
            target=lambda: self.lines.extend(self.popen.stderr), daemon=True
        )
        self._reader.start()

    def wait_line(self, text: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not any(text in line for line in self.lines):
            if time.monotonic() > deadline or self.popen.poll() is not None:
                raise AssertionError(f"no line with {text!r}:\n{self.text}")
            time.sleep(0.02)

    @property
    def text(self) -> str:
        return "".join(self.lines)

    def stop(self, timeout_s: float = 10.0) -> int:
        p = self.popen
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout_s)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout_s)
        self._reader.join(5.0)
        return p.returncode


@dataclass
class Flight:
    tel: Telemetry
    summary: dict
    plant: str
    vehicle: str

    def rms_error_vs_cmd_deg(self) -> float:
        err = angle_between_deg(self.tel.quat("true_"), self.tel.quat("cmd_"))
        return float(np.sqrt(np.mean(np.square(err))))

    def max_error_vs_cmd_deg(self) -> float:
        return float(np.max(angle_between_deg(self.tel.quat("true_"), self.tel.quat("cmd_"))))


def fly(
    tmp: Path,
    name: str,
    mission_text: str,
    *,
    during: Callable[[int, Proc], Any] | None = None,
    vehicle_args: tuple[str, ...] = ("--api", "none"),
    timeout_s: float = 90.0,
    mode: str = "realtime",
    relay: Callable[[int], int] | None = None,
) -> Flight:
    """One flight (see the module docstring); ``relay(plant_port) -> port`` puts something
    between the vehicle and the plant (the vehicle dials the port it returns)."""
    out = tmp / name
    out.mkdir(parents=True)
    mission = out / "mission.toml"
    mission.write_text(mission_text)
    port = free_port()
    plant = Proc(
        "plant",
        "--hil",
        f"udpin:127.0.0.1:{port}",
        "--mission",
        str(mission),
        "--mode",
        mode,
        "--log",
        str(out / "plant.csv"),
        "--summary-json",
        str(out / "summary.json"),
        priority=mode == "realtime",
    )
    vehicle = None
    try:
        plant.wait_line("waiting for the HIL peer", 60.0)
        vport = relay(port) if relay is not None else port
        vehicle = Proc(
            "vehicle",
            "--hil",
            f"udpout:127.0.0.1:{vport}",
            "--mission",
            str(mission),
            "--arm",
            "--spin-us",
            "0",
            "--log",
            str(out / "vehicle.csv"),
            *vehicle_args,
            priority=mode == "realtime",
        )
        plant.wait_line("plant: HIL peer (", 60.0)
        if during is not None:
            during(port, vehicle)
        plant.popen.wait(timeout_s)
    finally:
        plant.stop()
        if vehicle is not None:
            vehicle.stop()
    data = join_logs(out / "plant.csv", out / "vehicle.csv")
    write_csv(out / "telemetry.csv", TELEMETRY_COLUMNS, data)
    summary = json.loads((out / "summary.json").read_text())
    return Flight(
        Telemetry.from_rows(TELEMETRY_COLUMNS, data),
        summary,
        plant.text,
        vehicle.text if vehicle else "",
    )


FLOOD_SCRIPT = r"""
import ctypes, ctypes.util, os, socket, sys, time
host, port, rate, seconds, nice = (sys.argv[1], int(sys.argv[2]), float(sys.argv[3]),
                                   float(sys.argv[4]), int(sys.argv[5]))
os.nice(nice)
payloads = [bytes.fromhex(h) for h in sys.argv[6:]] or [b"x" * 40]
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
s.connect((host, port))
# sendmmsg(2): up to BATCH datagrams in one system call (Python has no binding: ctypes), so
# the flood's cost is the kernel's, not the interpreter's
class Iovec(ctypes.Structure):
    _fields_ = [("base", ctypes.c_void_p), ("len", ctypes.c_size_t)]
class Msghdr(ctypes.Structure):
    _fields_ = [("name", ctypes.c_void_p), ("namelen", ctypes.c_uint32),
                ("iov", ctypes.POINTER(Iovec)), ("iovlen", ctypes.c_size_t),
                ("control", ctypes.c_void_p), ("controllen", ctypes.c_size_t),
                ("flags", ctypes.c_int)]
class Mmsghdr(ctypes.Structure):
    _fields_ = [("hdr", Msghdr), ("len", ctypes.c_uint)]
BATCH, k = 256, len(payloads)
bufs = [ctypes.create_string_buffer(p, len(p)) for p in payloads]
iovs, msgs = (Iovec * BATCH)(), (Mmsghdr * BATCH)()
for i in range(BATCH):
    iovs[i].base, iovs[i].len = ctypes.cast(bufs[i % k], ctypes.c_void_p), len(payloads[i % k])
    msgs[i].hdr.iov, msgs[i].hdr.iovlen = ctypes.pointer(iovs[i]), 1
sendmmsg = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True).sendmmsg
fd, n, start = s.fileno(), 0, time.perf_counter()
end = start + seconds
while (now := time.perf_counter()) < end:
    due = min(int((now - start) * rate) - n, BATCH)
    if due > 0:
        sent = sendmmsg(fd, msgs, due, 0x40)  # MSG_DONTWAIT
        n += sent if sent > 0 else 0
    else:
        time.sleep(0.0005)
print(n, time.perf_counter() - start, flush=True)
"""


class LossyRelay:
    """A UDP relay (a thread) between a vehicle and a plant that drops, duplicates and
    reorders datagrams, each direction on its own, with a seeded generator.

    ``start(plant_port) -> port``: the vehicle sends to that port; the relay forwards to the
    plant from its own socket. A datagram held for reordering goes out after the next one in
    its direction (or after ``hold_s``). ``counts``: forwarded, dropped, duplicated,
    reordered.
    """

    def __init__(
        self, drop: float, duplicate: float, reorder: float, seed: int = 1, hold_s: float = 0.05
    ):
        self.p = (drop, duplicate, reorder)
        self.rng = np.random.default_rng(seed)
        self.hold_s = hold_s
        self.counts = {"forwarded": 0, "dropped": 0, "duplicated": 0, "reordered": 0}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self, plant_port: int) -> int:
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.connect(("127.0.0.1", plant_port))
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self.front.getsockname()[1]

    def _run(self) -> None:
        import select

        vehicle = None
        held: dict[str, tuple[bytes, float]] = {}
        drop, dup, reorder = self.p
        while not self._stop.is_set():
            r, _, _ = select.select((self.front, self.back), (), (), 0.005)
            now = time.monotonic()
            for way, (data, t) in list(held.items()):
                if now - t > self.hold_s:
                    self._send(way, data, vehicle)
                    del held[way]
            for sock in r:
                try:
                    data, addr = sock.recvfrom(65535)
                except OSError:
                    continue
                way = "up" if sock is self.front else "down"
                if way == "up":
                    vehicle = addr
                if vehicle is None:
                    continue
                x = self.rng.random()
                if x < drop:
                    self.counts["dropped"] += 1
                    continue
                if x < drop + reorder and way not in held:
                    self.counts["reordered"] += 1
                    held[way] = (data, now)
                    continue
                self._send(way, data, vehicle)
                if x < drop + reorder + dup:
                    self.counts["duplicated"] += 1
                    self._send(way, data, vehicle)
                if way in held:
                    self._send(way, held.pop(way)[0], vehicle)

    def _send(self, way: str, data: bytes, vehicle) -> None:
        self.counts["forwarded"] += 1
        try:
            if way == "up":
                self.back.send(data)
            else:
                self.front.sendto(data, vehicle)
        except OSError:
            pass

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self.front.close()
            self.back.close()


class Flood:
    """A separate process (``nice`` added to its niceness) sending ``payloads`` to
    ``(host, port)`` at up to ``rate_hz`` for ``seconds``, in ``sendmmsg`` batches;
    ``result()`` is (datagrams handed to the kernel, seconds it took)."""

    def __init__(
        self,
        port: int,
        rate_hz: float,
        seconds: float,
        payloads: list[bytes],
        host: str = "127.0.0.1",
        nice: int = 0,
    ):
        self.popen = subprocess.Popen(
            [
                sys.executable,
                "-c",
                FLOOD_SCRIPT,
                host,
                str(port),
                str(rate_hz),
                str(seconds),
                str(nice),
                *(p.hex() for p in payloads),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def result(self, timeout_s: float = 60.0) -> tuple[int, float]:
        out, _err = self.popen.communicate(timeout=timeout_s)
        n, t = out.split()
        return int(n), float(t)

    def kill(self) -> None:
        if self.popen.poll() is None:
            self.popen.kill()
            self.popen.wait(5)

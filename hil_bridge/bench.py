"""Bridge speed figures for ``quadhil bench`` (``run(quick) -> dict[str, float]``).

* ``bridge_encode_sensor_us`` ... ``bridge_decode_actuator_us``: the fast codec, one frame,
  beside ``pymavlink_pack_sensor_us`` / ``pymavlink_parse_sensor_us`` measured in the run.
* ``bridge_memory_us``: one lockstep exchange per tick in one process over the in-memory
  link: ``SimulatorEnd.send_tick`` (sensor record encoded), ``ControllerEnd.poll`` (decoded),
  ``ControllerEnd.answer`` (actuator record encoded), ``SimulatorEnd.poll_reply`` (decoded).
* ``bridge_udp_us`` / ``bridge_tcp_us``: the same exchange between two processes (this one
  the simulator, ``python -m hil_bridge.peer controller`` the null vehicle), and
  ``pingpong_udp_us`` / ``pingpong_tcp_us``: a bare socket ping-pong of the same byte sizes
  (74 B down, 93 B up) against ``python -m hil_bridge.peer echo``, in blocks alternating with
  the bridge's in the same run (loopback latency drifts with CPU power states, so the
  medians of interleaved blocks are compared); ``bridge_udp_ratio`` / ``bridge_tcp_ratio``.

Every peer process is stopped (terminate, then kill) whatever happens.
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import statistics
import sys
import time
from collections.abc import Iterator

from hil_bridge.link import MavLink
from hil_bridge.lockstep import SimulatorEnd
from hil_bridge.lockstep_controller import ControllerEnd
from hil_bridge.peer import peer_process
from hil_bridge.records import ActuatorFrame, SensorFrame
from hil_bridge.sockets import set_recv_timeout
from hil_bridge.transport import open_transport
from hil_bridge.transport_memory import memory_pair

_CONTROLS = (0.5, 0.5, 0.5, 0.5) + (0.0,) * 12


def _sensor(t_us: int) -> SensorFrame:
    return SensorFrame(
        t_us, (0.012, -0.034, -9.806), (0.0012, -0.0021, 0.0003), (0.21, 0.01, 0.42),
        1013.25, 0.0, 12.5, 21.0, 0x1FFF, 0,
    )  # fmt: skip


def _per_call_us(fn, n: int) -> float:
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


class _Replay:
    """A transport stub that hands out the same datagram on every read."""

    is_datagram = True
    url = "bench:replay"
    peer = "bench"
    generation = 1

    def __init__(self, frame: bytes):
        self.frame = frame

    def recv(self, timeout_s: float) -> bytes:
        return self.frame

    def send(self, data: bytes) -> bool:
        return True

    def close(self) -> None:
        pass


def codec_figures(n: int) -> dict[str, float]:
    """Encode: record -> frame. Decode: the link's receive path for one datagram (checksum,
    peer and sequence checks, record). Beside pymavlink's ``pack`` and ``parse_buffer``."""
    from pymavlink.dialects.v20 import common as mavlink

    from hil_bridge.codec import Encoder

    enc = Encoder(1, 200)
    s = _sensor(1000)
    a = ActuatorFrame(1000, _CONTROLS, 129, 1)
    fs = enc.sensor(s)
    fa = enc.actuator(a)
    rx_s = MavLink(_Replay(fs), 1, 1)
    rx_a = MavLink(_Replay(fa), 1, 200)
    for rx in (rx_s, rx_a):
        got = rx.recv(0.0)
        if len(got) != 1 or got[0].t_us != 1000:
            raise RuntimeError(f"bench: {rx.transport.frame[:10].hex()}... did not decode: {got}")
    mav = mavlink.MAVLink(None, 1, 200)
    msg = mav.decode(bytearray(fs))
    return {
        "bridge_encode_sensor_us": _per_call_us(lambda: enc.sensor(s), n),
        "bridge_decode_sensor_us": _per_call_us(lambda: rx_s.recv(0.0), n),
        "bridge_encode_actuator_us": _per_call_us(lambda: enc.actuator(a), n),
        "bridge_decode_actuator_us": _per_call_us(lambda: rx_a.recv(0.0), n),
        "pymavlink_pack_sensor_us": _per_call_us(lambda: msg.pack(mav), max(1, n // 5)),
        "pymavlink_parse_sensor_us": _per_call_us(lambda: mav.parse_buffer(fs), max(1, n // 5)),
    }


def memory_exchange_us(n: int) -> float:
    a, b = memory_pair()
    sim = SimulatorEnd(MavLink(a, 1, 200))
    ctl = ControllerEnd(MavLink(b, 1, 1), heartbeat=None)
    best = float("inf")
    t = 0
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            t += 1000
            sim.send_tick(_sensor(t))
            s = ctl.poll(0.0)
            ctl.answer(ActuatorFrame(s.t_us, _CONTROLS, 129, 1))
            if sim.poll_reply(0.0) is None:
                raise RuntimeError(f"memory bench: no reply at tick {t}")
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


@contextlib.contextmanager
def _pinned(cpu: int | None) -> Iterator[None]:
    """Run this process on one CPU for the block (restored after)."""
    if cpu is None:
        yield
        return
    old = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})
    try:
        yield
    finally:
        os.sched_setaffinity(0, old)


class _Pingpong:
    """Bare socket side of the reference round trip (server, like the simulator)."""

    def __init__(self, kind: str):
        self.kind = kind
        if kind == "udp":
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind(("127.0.0.1", 0))
            self.listener = None
        else:
            self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.listener.bind(("127.0.0.1", 0))
            self.listener.listen(1)
        self.port = (self.sock if kind == "udp" else self.listener).getsockname()[1]
        self.request = b"\x5a" * 74
        self.buf = bytearray(4096)

    def accept(self, timeout_s: float) -> None:
        if self.kind == "udp":
            self.sock.settimeout(timeout_s)
            _, addr = self.sock.recvfrom(4096)
            self.sock.connect(addr)
        else:
            self.listener.settimeout(timeout_s)
            self.sock, _ = self.listener.accept()
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        set_recv_timeout(self.sock, 5.0)  # one system call per read, as the bridge's

    def block_us(self, n: int, spin_s: float = 0.0) -> float:
        """Mean round trip [µs] of ``n`` exchanges; ``spin_s``: UDP, poll for each reply that
        long before sleeping in the read (``hil_bridge.sockets``' lockstep spin)."""
        sock, req, buf, view = self.sock, self.request, self.buf, memoryview(self.buf)
        t0 = time.perf_counter()
        if self.kind == "udp" and spin_s > 0:
            poll = select.poll()
            poll.register(sock.fileno(), select.POLLIN)
            spin_ns = int(spin_s * 1e9)
            clock = time.perf_counter_ns
            for _ in range(n):
                sock.send(req)
                end = clock() + spin_ns
                while not poll.poll(0) and clock() < end:
                    pass
                sock.recv_into(buf)
        elif self.kind == "udp":
            for _ in range(n):
                sock.send(req)
                sock.recv_into(buf)
        else:
            for _ in range(n):
                sock.send(req)
                got = 0
                while got < 93:
                    got += sock.recv_into(view[got:93])
        return (time.perf_counter() - t0) / n * 1e6

    def close(self) -> None:
        self.sock.close()
        if self.listener is not None:
            self.listener.close()


class _Bridge:
    """Simulator side of the bridge round trip."""

    def __init__(self, kind: str):
        self.transport = open_transport(f"{'udpin' if kind == 'udp' else 'tcpin'}:127.0.0.1:0")
        self.port = self.transport.local_address[1]
        self.link = MavLink(self.transport, 1, 200)
        self.sim = SimulatorEnd(self.link, reply_timeout_s=5.0)
        self.t_us = 0

    def boot(self, timeout_s: float) -> None:
        self.sim.boot(lambda k: (_sensor(1000), ()), timeout_s=timeout_s)
        self.t_us = 1000

    def block_us(self, n: int) -> float:
        sim = self.sim
        t = self.t_us
        t0 = time.perf_counter()
        for _ in range(n):
            t += 1000
            sim.send_tick(_sensor(t))
            sim.wait_reply()
        self.t_us = t
        return (time.perf_counter() - t0) / n * 1e6

    def close(self) -> None:
        self.link.close()


def two_process_figures(
    kind: str, ticks: int, rounds: int, cpus: tuple[int | None, int | None] = (None, None)
) -> dict[str, float]:
    """Interleaved blocks of bridge and bare ping-pong round trips over ``kind`` (udp/tcp),
    this process on ``cpus[0]`` and the peers on ``cpus[1]`` (None: wherever the OS puts
    them). Keys ``bridge_<kind>_us``, ``pingpong_<kind>_us``, ``bridge_<kind>_ratio``."""
    bridge = _Bridge(kind)
    pp = _Pingpong(kind)
    client = "udpout" if kind == "udp" else "tcp"
    total = ticks * (rounds + 1)
    me, them = cpus
    try:
        with (
            _pinned(me),
            peer_process("controller", "--url", f"{client}:127.0.0.1:{bridge.port}",
                         "--idle-timeout-s", "10", cpu=them),
            peer_process("echo", "--url", f"{client}:127.0.0.1:{pp.port}", "--idle-timeout-s",
                         "10", "--ticks", str(total), cpu=them),
        ):  # fmt: skip
            bridge.boot(timeout_s=15.0)
            pp.accept(timeout_s=15.0)
            bridge.block_us(ticks)  # warm up both paths
            pp.block_us(ticks)
            b_blocks, p_blocks = [], []
            for _ in range(rounds):
                p_blocks.append(pp.block_us(ticks))
                b_blocks.append(bridge.block_us(ticks))
        b = statistics.median(b_blocks)
        p = statistics.median(p_blocks)
        snap = bridge.link.counters.snapshot()
        return {
            f"bridge_{kind}_us": b,
            f"pingpong_{kind}_us": p,
            f"bridge_{kind}_ratio": b / p,
            f"bridge_{kind}_rtt_p50_us": snap.latency_p50_us,
            f"bridge_{kind}_rtt_p99_us": snap.latency_p99_us,
        }
    finally:
        bridge.close()
        pp.close()


def pingpong_figures(kind: str, ticks: int, rounds: int, spin_s: float = 0.0) -> float:
    """Median [µs] over ``rounds`` blocks of ``ticks`` bare ping-pong round trips over
    ``kind`` against ``python -m hil_bridge.peer echo``, both placed by the OS scheduler;
    ``spin_s`` > 0 (UDP): both ends poll for the next message that long before sleeping."""
    pp = _Pingpong(kind)
    client = "udpout" if kind == "udp" else "tcp"
    args = ["echo", "--url", f"{client}:127.0.0.1:{pp.port}", "--idle-timeout-s", "10",
            "--ticks", str(ticks * (rounds + 1)), "--spin-us", str(spin_s * 1e6)]  # fmt: skip
    try:
        with peer_process(*args):
            pp.accept(timeout_s=15.0)
            pp.block_us(ticks, spin_s)  # warm up
            return statistics.median(pp.block_us(ticks, spin_s) for _ in range(rounds))
    finally:
        pp.close()


def usable_cpus() -> list[int]:
    try:
        return sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - platforms without affinity
        return []


def run(quick: bool = False) -> dict[str, float]:
    """Every bridge figure (see the module docstring); ``quick`` runs fewer ticks.

    The two-process figures are measured with both processes pinned to one CPU (the
    headline keys: the bridge and the bare ping-pong then run under the same scheduling,
    so the ratio is what the bridge adds), and, with two CPUs or more, on two CPUs
    (``*_split_*`` keys: the usual deployment, where the wake-up of an idle CPU is part of
    every round trip). Left to itself the scheduler often places the two workloads
    differently, which would compare a same-CPU ping-pong with a cross-CPU bridge.
    """
    n = 2000 if quick else 20000
    figures = codec_figures(n)
    figures["bridge_memory_us"] = memory_exchange_us(n)
    ticks, rounds = (1000, 3) if quick else (4000, 7)
    cpus = usable_cpus()
    same = (cpus[0], cpus[0]) if cpus else (None, None)
    for kind in ("udp", "tcp"):
        figures.update(two_process_figures(kind, ticks, rounds, same))
    if len(cpus) >= 2:
        for kind in ("udp", "tcp"):
            split = two_process_figures(kind, ticks, rounds, (cpus[0], cpus[1]))
            figures.update({k.replace(f"_{kind}_", f"_{kind}_split_"): v for k, v in split.items()})
    return figures


if __name__ == "__main__":
    for key, value in run(quick="--quick" in sys.argv).items():
        print(f"{key:<28} {value:10.3f}")

"""``python -m hil_bridge.peer``: null endpoints for two-process tests and the benchmark.

    python -m hil_bridge.peer controller --url udpout:127.0.0.1:PORT --ticks 10000
    python -m hil_bridge.peer echo --url udpout:127.0.0.1:PORT --request-bytes 74 --reply-bytes 93

``controller`` is the vehicle side of the HIL link with a null control law: a
``ControllerEnd`` that answers every sensor frame with a constant armed command, checks that
the sensor times arrive exactly once, in order and evenly spaced, and at exit prints one
JSON object (ticks answered, first and last ``time_usec``, gaps, the link counters).
``echo`` is the bare reference: a raw socket that answers each request of
``--request-bytes`` with ``--reply-bytes`` bytes, no MAVLink at all; with ``--spin-us`` it
polls for each request that long before sleeping in the read (as the lockstep processes do,
``hil_bridge.sockets``).

Both stop after ``--ticks`` answers, after ``--idle-timeout-s`` without traffic once it
has started, or after ``--start-timeout-s`` without a first message (exit status 3).
``peer_process(*args)`` runs one as a child process (the tests, the benchmark).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import select
import socket
import subprocess
import sys
import time
from collections.abc import Iterator

from hil_bridge.sockets import set_recv_timeout
from hil_bridge.transport import parse_url


@contextlib.contextmanager
def peer_process(
    *args: str, capture: bool = False, cpu: int | None = None
) -> Iterator[subprocess.Popen]:
    """``python -m hil_bridge.peer ARGS`` as a child process, stopped (terminate, then kill)
    when the block ends, whatever happens. capture : pipe its stdout (text: the JSON report)
    instead of discarding it; stderr is always piped. cpu : pin it to this CPU."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hil_bridge.peer", *args],
        stdout=subprocess.PIPE if capture else subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        if cpu is not None:
            os.sched_setaffinity(proc.pid, {cpu})
        yield proc
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=3)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()


def _controller(args: argparse.Namespace) -> int:
    from hil_bridge.link import MavLink
    from hil_bridge.lockstep_controller import ControllerEnd
    from hil_bridge.records import ActuatorFrame
    from hil_bridge.transport import open_transport

    link = MavLink(
        open_transport(args.url),
        system_id=1,
        component_id=1,
        signing=args.signing_key,
        tlog_path=args.tlog,
        tlog_flush_frames=args.tlog_flush_frames,
    )
    ctl = ControllerEnd(link)
    controls = (args.motor,) * 4 + (0.0,) * 12
    answered = 0
    first = last = None
    gaps = 0
    step = args.expect_step_us
    started = time.monotonic()
    status = 0
    try:
        while args.ticks <= 0 or answered < args.ticks:
            s = ctl.poll(args.idle_timeout_s if first is not None else 0.2)
            if s is None:
                if first is not None:
                    break  # idle: the simulator stopped
                if time.monotonic() - started > args.start_timeout_s:
                    status = 3
                    break
                continue
            t = s.t_us
            if first is None:
                first = t
            elif step and t - last != step:
                gaps += 1
            last = t
            ctl.answer(ActuatorFrame(t, controls, 129, 1))
            answered += 1
        link.flush()
        report = {
            "answered": answered,
            "first_t_us": first,
            "last_t_us": last,
            "gaps": gaps,
            "counters": link.counters.snapshot().as_dict(),
        }
        print(json.dumps(report), flush=True)
    finally:
        link.close()
    return status


def _echo(args: argparse.Namespace) -> int:
    spec = parse_url(args.url)
    reply = b"\xa5" * args.reply_bytes
    need = args.request_bytes
    if spec.scheme == "udpout":
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.connect((spec.host, spec.port))
        sock.send(b"hello")
        stream = False
    elif spec.scheme == "tcp":
        deadline = time.monotonic() + args.start_timeout_s
        while True:
            try:
                sock = socket.create_connection((spec.host, spec.port), timeout=1.0)
                break
            except OSError:
                if time.monotonic() > deadline:
                    return 3
                time.sleep(0.05)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        stream = True
    else:
        print(f"echo: needs udpout: or tcp:, got {args.url!r}", file=sys.stderr)
        return 2
    set_recv_timeout(sock, args.start_timeout_s)
    buf = bytearray(65536)
    view = memoryview(buf)
    answered = 0
    spin_ns = int(args.spin_us * 1e3)
    poll = select.poll()
    poll.register(sock.fileno(), select.POLLIN)
    clock = time.perf_counter_ns
    try:
        while args.ticks <= 0 or answered < args.ticks:
            if spin_ns and answered:
                end = clock() + spin_ns
                while not poll.poll(0) and clock() < end:
                    pass
            if stream:
                got = 0
                while got < need:
                    n = sock.recv_into(view[got:need])
                    if n == 0:
                        return 0
                    got += n
            else:
                sock.recv_into(buf)
            sock.send(reply)
            answered += 1
            if answered == 1:
                set_recv_timeout(sock, args.idle_timeout_s)
    except (TimeoutError, BlockingIOError):  # the wait for the next request timed out
        pass
    finally:
        sock.close()
    print(json.dumps({"answered": answered}), flush=True)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m hil_bridge.peer", description=__doc__.split("\n")[0]
    )
    sub = p.add_subparsers(dest="role", required=True)
    for name in ("controller", "echo"):
        s = sub.add_parser(name)
        s.add_argument("--url", required=True, help="udpout:HOST:PORT, tcp:HOST:PORT, DEVICE,BAUD")
        s.add_argument("--ticks", type=int, default=0, help="stop after this many answers")
        s.add_argument("--idle-timeout-s", type=float, default=2.0)
        s.add_argument("--start-timeout-s", type=float, default=10.0)
        if name == "controller":
            s.add_argument("--expect-step-us", type=int, default=0, help="count uneven steps")
            s.add_argument("--motor", type=float, default=0.5, help="constant motor command")
            s.add_argument("--signing-key", default=None, help="64 hex digits or a key file")
            s.add_argument("--tlog", default=None, help="write the link's frames here")
            s.add_argument("--tlog-flush-frames", type=int, default=64)
        else:
            s.add_argument("--request-bytes", type=int, default=74)
            s.add_argument("--reply-bytes", type=int, default=93)
            s.add_argument(
                "--spin-us",
                type=float,
                default=0.0,
                help="poll for each request this long before sleeping (0: never)",
            )
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return _controller(args) if args.role == "controller" else _echo(args)


if __name__ == "__main__":
    sys.exit(main())

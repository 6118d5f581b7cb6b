"""Timed socket reads with one system call on the lockstep path, and an optional bounded spin.

Python's ``settimeout`` makes every ``recv`` a ``poll`` plus a ``recv`` (two system calls, a
few µs each, which is most of a loopback round trip). Instead the socket stays in blocking
mode and a long wait uses the kernel's ``SO_RCVTIMEO`` (set only when the value changes: the
lockstep wait is the same every tick), a zero wait uses ``MSG_DONTWAIT``, and a short wait
(< ``PRECISE_BELOW_S``, where ``SO_RCVTIMEO``'s jiffy granularity would overshoot by up to a
few ms) uses ``select`` then a non-blocking read.

Spin (``set_spin``): a thread that sleeps in ``recv`` is woken by the kernel when a datagram
arrives, and on an idle CPU that wake-up costs tens of µs, often more than the lockstep
peer's whole answer. With a spin budget, a wait first polls the socket without sleeping
(``poll`` with a zero timeout, about 0.4 µs a try) for up to the budget, then sleeps as
before for the rest of the timeout. The spin adapts: a wait that outlasts the budget turns it
off, and it comes back on the next wait that ends within the budget, so a peer that answers
at its own pace (real-time mode, a slow autopilot) costs one spun-out budget, not a core.
Real time gets no spin on purpose: on a 2-vCPU virtual machine a process polling while its
peer sleeps was measured to delay the peer's wake-ups (and the plant's pacer) by hundreds
of µs, so the plant spins in lockstep only and the vehicle's rule keeps it off at 1 ms.
"""

from __future__ import annotations

import select
import socket
import struct
import sys
import time

PRECISE_BELOW_S = 0.05
LOCKSTEP_SPIN_S = 300e-6  # the processes' default spin budget in lockstep (CLI --spin-us)
_TIMEVAL = struct.Struct("@ll")
_DONTWAIT = getattr(socket, "MSG_DONTWAIT", 0)
_HAVE_RCVTIMEO = sys.platform.startswith("linux") and _DONTWAIT != 0
_HAVE_POLL = hasattr(select, "poll")
_perf_ns = time.perf_counter_ns


def _rcvtimeo(timeout_s: float) -> bytes:
    """``SO_RCVTIMEO`` value of ``timeout_s``; never all zero (that would mean no timeout)."""
    sec = int(timeout_s)
    usec = int((timeout_s - sec) * 1e6)
    return _TIMEVAL.pack(sec, max(1, usec) if sec == 0 else usec)


class TimedReader:
    """Reads of one blocking socket with per-call timeouts (see the module docstring)."""

    __slots__ = ("_poll", "_rcvtimeo", "_spin_ns", "_spinning", "sock", "spins", "spun_out")

    def __init__(self, sock: socket.socket, spin_s: float = 0.0):
        self.sock = sock
        sock.setblocking(True)
        self._rcvtimeo = -1.0  # the SO_RCVTIMEO in force (-1: none)
        if not _HAVE_RCVTIMEO:  # portable fallback: Python's own timeout machinery
            sock.settimeout(0.0)
        self._poll = None
        self._spin_ns = 0
        self._spinning = False
        self.spins = 0  # waits that found data while spinning
        self.spun_out = 0  # waits that spent the whole budget, then slept
        self.set_spin(spin_s)

    def set_spin(self, spin_s: float) -> None:
        """Poll for up to ``spin_s`` before sleeping in a wait (0: never spin)."""
        if not spin_s >= 0.0:
            raise ValueError(f"spin_s must be >= 0, got {spin_s!r}")
        self._spin_ns = int(spin_s * 1e9) if _HAVE_POLL and _HAVE_RCVTIMEO else 0
        self._spinning = self._spin_ns > 0
        if self._spin_ns and self._poll is None:
            self._poll = select.poll()
            self._poll.register(self.sock.fileno(), select.POLLIN | select.POLLERR)

    @property
    def spin_s(self) -> float:
        return self._spin_ns / 1e9

    def _set_rcvtimeo(self, timeout_s: float) -> None:
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, _rcvtimeo(timeout_s))
        self._rcvtimeo = timeout_s

    def wait_readable(self, timeout_s: float) -> bool:
        r, _, _ = select.select((self.sock,), (), (), max(0.0, timeout_s))
        return bool(r)

    def _spin(self, timeout_s: float) -> float | None:
        """Poll until readable (None: read at once) or the budget is spent (the timeout left
        for the sleeping wait; <= 0 when nothing is left)."""
        budget = self._spin_ns
        start = _perf_ns()
        end = start + budget
        poll = self._poll.poll  # type: ignore[union-attr]
        while True:
            if poll(0):
                self.spins += 1
                return None
            now = _perf_ns()
            if now >= end:
                break
        self._spinning = False  # a long wait: sleep at once next time (see the docstring)
        self.spun_out += 1
        return timeout_s - (now - start) / 1e9

    def _read(self, fn, bufsize: int, timeout_s: float):
        """One timed read with ``fn`` (``sock.recv`` or ``sock.recvfrom``)."""
        if timeout_s <= 0.0:
            return fn(bufsize, _DONTWAIT)
        if self._spin_ns:
            if self._spinning:
                left = self._spin(timeout_s)
                if left is None:
                    return fn(bufsize, _DONTWAIT)
                if left <= 0.0:
                    return None
                return self._sleep_read(fn, bufsize, left)
            start = _perf_ns()
            got = self._sleep_read(fn, bufsize, timeout_s)
            if got is not None and _perf_ns() - start <= self._spin_ns:
                self._spinning = True  # the peer answers within the budget again
            return got
        return self._sleep_read(fn, bufsize, timeout_s)

    def _sleep_read(self, fn, bufsize: int, timeout_s: float):
        if timeout_s < PRECISE_BELOW_S:
            if not self.wait_readable(timeout_s):
                return None
            return fn(bufsize, _DONTWAIT)
        if timeout_s != self._rcvtimeo:
            self._set_rcvtimeo(timeout_s)
        return fn(bufsize)

    def recv(self, bufsize: int, timeout_s: float) -> bytes | None:
        """Bytes, or None on timeout. Connection errors propagate (OSError)."""
        sock = self.sock
        try:
            if not _HAVE_RCVTIMEO:
                if timeout_s > 0 and not self.wait_readable(timeout_s):
                    return None
                return sock.recv(bufsize)
            if timeout_s == self._rcvtimeo and not self._spin_ns:
                return sock.recv(bufsize)  # the lockstep wait: the kernel timeout is set
            return self._read(sock.recv, bufsize, timeout_s)
        except BlockingIOError:
            return None

    def recvfrom(self, bufsize: int, timeout_s: float) -> tuple[bytes, object] | None:
        """(bytes, address), or None on timeout."""
        sock = self.sock
        try:
            if not _HAVE_RCVTIMEO:
                if timeout_s > 0 and not self.wait_readable(timeout_s):
                    return None
                return sock.recvfrom(bufsize)
            if timeout_s == self._rcvtimeo and not self._spin_ns:
                return sock.recvfrom(bufsize)
            return self._read(sock.recvfrom, bufsize, timeout_s)
        except BlockingIOError:
            return None


def set_recv_timeout(sock: socket.socket, timeout_s: float) -> None:
    """Blocking socket whose reads give up after ``timeout_s`` with one system call
    (``SO_RCVTIMEO``; a timed-out read raises ``BlockingIOError``), or Python's timeout
    (``TimeoutError``) where that option is not available."""
    if _HAVE_RCVTIMEO:
        sock.setblocking(True)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, _rcvtimeo(timeout_s))
    else:
        sock.settimeout(timeout_s)


def send_flags() -> int:
    """Flags for a datagram send that must never block."""
    return _DONTWAIT

"""Timed socket reads with one system call on the lockstep path.

Python's ``settimeout`` makes every ``recv`` a ``poll`` plus a ``recv`` (two system calls, a
few µs each, which is most of a loopback round trip). Instead the socket stays in blocking
mode and a long wait uses the kernel's ``SO_RCVTIMEO`` (set only when the value changes: the
lockstep wait is the same every tick), a zero wait uses ``MSG_DONTWAIT``, and a short wait
(< ``PRECISE_BELOW_S``, where ``SO_RCVTIMEO``'s jiffy granularity would overshoot by up to a
few ms) uses ``select`` then a non-blocking read.
"""

from __future__ import annotations

import select
import socket
import struct
import sys

PRECISE_BELOW_S = 0.05
_TIMEVAL = struct.Struct("@ll")
_DONTWAIT = getattr(socket, "MSG_DONTWAIT", 0)
_HAVE_RCVTIMEO = sys.platform.startswith("linux") and _DONTWAIT != 0


class TimedReader:
    """Reads of one blocking socket with per-call timeouts (see the module docstring)."""

    __slots__ = ("_rcvtimeo", "sock")

    def __init__(self, sock: socket.socket):
        self.sock = sock
        sock.setblocking(True)
        self._rcvtimeo = -1.0  # the SO_RCVTIMEO in force (-1: none); read by the transports
        if not _HAVE_RCVTIMEO:  # portable fallback: Python's own timeout machinery
            sock.settimeout(0.0)

    def _set_rcvtimeo(self, timeout_s: float) -> None:
        sec = int(timeout_s)
        usec = max(1, int((timeout_s - sec) * 1e6)) if sec == 0 else int((timeout_s - sec) * 1e6)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, _TIMEVAL.pack(sec, usec))
        self._rcvtimeo = timeout_s

    def wait_readable(self, timeout_s: float) -> bool:
        r, _, _ = select.select((self.sock,), (), (), max(0.0, timeout_s))
        return bool(r)

    def recv(self, bufsize: int, timeout_s: float) -> bytes | None:
        """Bytes, or None on timeout. Connection errors propagate (OSError)."""
        sock = self.sock
        try:
            if not _HAVE_RCVTIMEO:
                if timeout_s > 0 and not self.wait_readable(timeout_s):
                    return None
                return sock.recv(bufsize)
            if timeout_s <= 0.0:
                return sock.recv(bufsize, _DONTWAIT)
            if timeout_s < PRECISE_BELOW_S:
                if not self.wait_readable(timeout_s):
                    return None
                return sock.recv(bufsize, _DONTWAIT)
            if timeout_s != self._rcvtimeo:
                self._set_rcvtimeo(timeout_s)
            return sock.recv(bufsize)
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
            if timeout_s <= 0.0:
                return sock.recvfrom(bufsize, _DONTWAIT)
            if timeout_s < PRECISE_BELOW_S:
                if not self.wait_readable(timeout_s):
                    return None
                return sock.recvfrom(bufsize, _DONTWAIT)
            if timeout_s != self._rcvtimeo:
                self._set_rcvtimeo(timeout_s)
            return sock.recvfrom(bufsize)
        except BlockingIOError:
            return None


def set_recv_timeout(sock: socket.socket, timeout_s: float) -> None:
    """Blocking socket whose reads give up after ``timeout_s`` with one system call
    (``SO_RCVTIMEO``; a timed-out read raises ``BlockingIOError``), or Python's timeout
    (``TimeoutError``) where that option is not available."""
    if _HAVE_RCVTIMEO:
        sock.setblocking(True)
        sec = int(timeout_s)
        usec = max(1, int((timeout_s - sec) * 1e6)) if sec == 0 else int((timeout_s - sec) * 1e6)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, _TIMEVAL.pack(sec, usec))
    else:
        sock.settimeout(timeout_s)


def send_flags() -> int:
    """Flags for a datagram send that must never block."""
    return _DONTWAIT

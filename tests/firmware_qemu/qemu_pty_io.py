"""Raw byte I/O on a QEMU pseudo-terminal for the board tests, every wait bounded."""

from __future__ import annotations

import contextlib
import os
import select
import time
import tty


class PtyEnd:
    """The host side of one emulated UART (``/dev/pts/N`` opened raw, non-blocking)."""

    def __init__(self, path: str):
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        self.pending = b""

    def write_all(self, data: bytes, timeout_s: float = 20.0) -> None:
        view = memoryview(data)
        deadline = time.monotonic() + timeout_s
        while view:
            try:
                view = view[os.write(self.fd, view) :]
            except BlockingIOError:
                pass
            except OSError:
                return  # the test closed this end (a flood writer left running)
            if view:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"{len(view)} bytes not written within {timeout_s} s")
                select.select((), (self.fd,), (), 0.05)

    def _fill(self, deadline: float) -> None:
        select.select((self.fd,), (), (), max(0.0, min(0.05, deadline - time.monotonic())))
        with contextlib.suppress(BlockingIOError):
            self.pending += os.read(self.fd, 65536)

    def read_exactly(self, n: int, timeout_s: float = 20.0) -> bytes:
        deadline = time.monotonic() + timeout_s
        while len(self.pending) < n and time.monotonic() < deadline:
            self._fill(deadline)
        out, self.pending = self.pending[:n], self.pending[n:]
        return out

    def read_line(self, timeout_s: float = 20.0) -> str:
        deadline = time.monotonic() + timeout_s
        while b"\n" not in self.pending and time.monotonic() < deadline:
            self._fill(deadline)
        line, sep, self.pending = self.pending.partition(b"\n")
        if not sep:
            raise TimeoutError(f"no line within {timeout_s} s (got {line!r})")
        return line.decode("ascii")

    def close(self) -> None:
        os.close(self.fd)

"""A null-modem cable between two processes: two pseudo-terminals joined by a relay thread.

Serial runs with no device named fly the plant and the vehicle on the two ends of this
cable, each opening its own ``/dev/pts/N`` like a real UART (raw mode, no echo). The relay
copies bytes both ways as they come; it adds no pacing (the serial budget is the bridge's
business) and stops when asked or when an end closes.
"""

from __future__ import annotations

import contextlib
import os
import select
import termios
import threading
import tty


class PtyRelay:
    """Two linked pty devices; ``device_a`` and ``device_b`` are their paths."""

    def __init__(self) -> None:
        self._masters: list[int] = []
        self._slaves: list[int] = []
        paths = []
        for _ in range(2):
            master, slave = os.openpty()
            tty.setraw(slave)
            attrs = termios.tcgetattr(slave)
            attrs[3] &= ~termios.ECHO
            termios.tcsetattr(slave, termios.TCSANOW, attrs)
            self._masters.append(master)
            self._slaves.append(slave)  # kept open so the pty survives until both ends attach
            paths.append(os.ttyname(slave))
        self.device_a, self.device_b = paths
        self._stop_r, self._stop_w = os.pipe()
        self._thread = threading.Thread(target=self._run, name="pty-relay", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        a, b = self._masters
        peer = {a: b, b: a}
        while True:
            try:
                ready, _, _ = select.select([a, b, self._stop_r], [], [], 1.0)
            except (OSError, ValueError):
                return
            if self._stop_r in ready:
                return
            for fd in ready:
                try:
                    data = os.read(fd, 65536)
                except OSError:
                    continue  # no process has the slave open right now (EIO): wait
                if not data:
                    continue
                view = memoryview(data)
                while view:
                    try:
                        n = os.write(peer[fd], view)
                    except BlockingIOError:
                        continue
                    except OSError:
                        break
                    view = view[n:]

    def close(self) -> None:
        if self._stop_w < 0:
            return
        os.write(self._stop_w, b"x")
        self._thread.join(timeout=2.0)
        for fd in (*self._masters, *self._slaves, self._stop_r, self._stop_w):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._stop_w = -1

    def __enter__(self) -> PtyRelay:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

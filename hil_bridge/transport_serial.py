"""Serial transport (``DEVICE,BAUD``) and a pseudo-terminal pair for tests and virtual links.

pyserial opens and configures the port (baud, 8N1, raw, no flow control); reads and writes
then go straight to its file descriptor (``select`` + ``os.read``/``os.write``), because
pyserial's ``timeout`` setter reconfigures the port with ``tcsetattr`` on every change.

``pty_pair()`` makes a pseudo-terminal: the returned ``PtyTransport`` drives the master side
and ``slave_path`` (``/dev/pts/N``) is what the other process opens as a serial device, e.g.
``open_transport(f"{slave_path},921600")``. The slave is put in raw mode at once, so nothing
is echoed or translated.

A device that vanishes (USB unplugged: EIO, or end of file) counts a peer loss; the
transport then reopens it at most every ``reopen_interval_s``.
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import time

from hil_bridge.transport import TransportBase, TransportError

_BUFSIZE = 65536


class _FdStream(TransportBase):
    """Byte stream over one file descriptor (a tty)."""

    _fd: int

    def __init__(self, url: str, write_timeout_s: float):
        super().__init__(url)
        self._write_timeout_s = write_timeout_s

    def _reopen(self) -> bool:
        return False

    def fileno(self) -> int:
        """The tty's descriptor, for ``select``/``poll`` (changes if the port is reopened)."""
        return self._fd

    def _lost(self) -> None:
        self._peer_down()

    def send(self, data: bytes) -> bool:
        if self.closed:
            raise TransportError(f"{self.url}: send after close")
        if self.peer is None and not self._reopen():
            self.dropped += 1
            return False
        view = memoryview(data)
        deadline = time.monotonic() + self._write_timeout_s
        try:
            while view:
                try:
                    n = os.write(self._fd, view)
                except BlockingIOError:
                    n = 0
                view = view[n:]
                if view:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        self.dropped += 1
                        return False
                    select.select((), (self._fd,), (), left)
        except OSError:
            self.dropped += 1
            self._lost()
            return False
        return True

    def recv(self, timeout_s: float) -> bytes | None:
        if self.closed:
            raise TransportError(f"{self.url}: recv after close")
        if self.peer is None and not self._reopen():
            if timeout_s > 0:
                time.sleep(min(timeout_s, 0.05))
            return None
        fd = self._fd
        try:
            r, _, _ = select.select((fd,), (), (), max(0.0, timeout_s))
            if not r:
                return None
            data = os.read(fd, _BUFSIZE)
        except BlockingIOError:
            return None
        except OSError as exc:
            if exc.errno in (errno.EIO, errno.ENXIO, errno.EBADF, errno.ENODEV):
                self._lost()
                return None
            raise
        if not data:
            self._lost()
            return None
        return data


class SerialTransport(_FdStream):
    """``DEVICE,BAUD`` through pyserial (8N1, raw, no flow control, exclusive access)."""

    def __init__(
        self,
        device: str,
        baud: int,
        *,
        url: str | None = None,
        write_timeout_s: float = 1.0,
        reopen_interval_s: float = 0.5,
        exclusive: bool = True,
    ):
        super().__init__(url or f"{device},{baud}", write_timeout_s)
        self.device = device
        self.baud = baud
        self._exclusive = exclusive
        self._reopen_interval_s = reopen_interval_s
        self._next_reopen = 0.0
        self._serial = None
        try:
            self._open()
        except Exception as exc:
            raise TransportError(f"{self.url}: cannot open serial port {device}: {exc}") from exc

    def _open(self) -> None:
        import serial  # pyserial; imported here so other transports do not need it

        ser = serial.Serial(
            self.device,
            self.baud,
            bytesize=serial.EIGHTBITS,
            parity=serial.PARITY_NONE,
            stopbits=serial.STOPBITS_ONE,
            timeout=0,
            xonxoff=False,
            rtscts=False,
            exclusive=self._exclusive,
        )
        self._serial = ser
        self._fd = ser.fileno()
        self._peer_up(self.device)

    def _reopen(self) -> bool:
        now = time.monotonic()
        if now < self._next_reopen:
            return False
        self._next_reopen = now + self._reopen_interval_s
        self._close_port()
        try:
            self._open()
        except Exception:
            return False
        return True

    def _close_port(self) -> None:
        if self._serial is not None:
            with contextlib.suppress(Exception):
                self._serial.close()
            self._serial = None

    def _lost(self) -> None:
        self._close_port()
        self._peer_down()

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._close_port()


class PtyTransport(_FdStream):
    """The master side of a pseudo-terminal (see ``pty_pair``)."""

    def __init__(
        self, master_fd: int, slave_fd: int, slave_path: str, write_timeout_s: float = 1.0
    ):
        super().__init__(f"pty:{slave_path}", write_timeout_s)
        self._fd = master_fd
        self._slave_fd = slave_fd  # held open so the master never sees EIO between users
        self.slave_path = slave_path
        self._peer_up(slave_path)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            for fd in (self._fd, self._slave_fd):
                with contextlib.suppress(OSError):
                    os.close(fd)


def pty_pair() -> PtyTransport:
    """A pseudo-terminal: the master as a transport, ``.slave_path`` for the other side."""
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    tty.setraw(master)
    os.set_blocking(master, False)
    return PtyTransport(master, slave, os.ttyname(slave))

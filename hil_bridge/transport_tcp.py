"""TCP transports: ``tcpin`` (server, the simulator, PX4's convention) and ``tcp`` (client).

Both ends set TCP_NODELAY (a lockstep frame must not wait for Nagle).

The server listens (127.0.0.1 by default) and serves one peer at a time: a second client
that connects while a peer is served is accepted and closed at once (``foreign_peer``).
When the peer closes or resets the connection, ``peer_losses`` goes up, ``on_peer_lost`` is
called, ``peer`` becomes None, and the next client that connects is served (a new
``generation``). Sends with no peer are counted in ``dropped``.

The client dials the server and, while not connected, dials again at most every
``retry_interval_s`` (50 ms) from ``recv`` and ``send``, as PX4 does; after a loss it
reconnects the same way (``reconnect=False`` stops after the first connection).

A send that cannot complete within ``send_timeout_s`` (peer not reading) drops the
connection: a half-sent frame would corrupt the stream.
"""

from __future__ import annotations

import contextlib
import select
import socket
import struct
import time

from hil_bridge.sockets import TimedReader
from hil_bridge.transport import TransportBase, TransportError

_BUFSIZE = 65536
_TIMEVAL = struct.Struct("@ll")


def _tune(sock: socket.socket, send_timeout_s: float) -> None:
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    sec = int(send_timeout_s)
    usec = int((send_timeout_s - sec) * 1e6)
    with contextlib.suppress(OSError):  # platforms without SO_SNDTIMEO keep blocking sends
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDTIMEO, _TIMEVAL.pack(sec, usec))


class _TcpTransport(TransportBase):
    """What both ends share: the one connection served, its reader and its loss."""

    def __init__(self, url: str, send_timeout_s: float):
        super().__init__(url)
        self._send_timeout_s = send_timeout_s
        self._conn: socket.socket | None = None
        self._reader: TimedReader | None = None
        self._spin_s = 0.0

    def _serve(self, conn: socket.socket, addr: object) -> None:
        _tune(conn, self._send_timeout_s)
        self._conn = conn
        self._reader = TimedReader(conn, self._spin_s)
        self._peer_up(addr)

    def _lose(self) -> None:
        conn = self._conn
        self._conn = None
        self._reader = None
        if conn is not None:
            with contextlib.suppress(OSError):
                conn.close()
        self._peer_down()

    def _send_on(self, conn: socket.socket, data: bytes) -> bool:
        """``data`` on the served connection; a failed write drops it and loses the peer."""
        try:
            conn.sendall(data)
            return True
        except OSError:
            self.dropped += 1
            self._lose()
            return False

    def _read(self, timeout_s: float) -> bytes | None:
        """What the served connection has within ``timeout_s`` (None: nothing); a reset or
        the peer's orderly close loses the peer."""
        try:
            data = self._reader.recv(_BUFSIZE, timeout_s)  # type: ignore[union-attr]
        except OSError:
            self._lose()
            return None
        if data is None:
            return None
        if not data:  # orderly close by the peer
            self._lose()
            return None
        return data

    def set_spin(self, spin_s: float) -> None:
        """Poll for up to ``spin_s`` before sleeping in a wait (``hil_bridge.sockets``);
        kept for every connection."""
        if not spin_s >= 0.0:
            raise ValueError(f"spin_s must be >= 0, got {spin_s!r}")
        self._spin_s = spin_s
        if self._reader is not None:
            self._reader.set_spin(spin_s)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            if self._conn is not None:
                self._conn.close()
                self._conn = None


class TcpServerTransport(_TcpTransport):
    """``tcpin:HOST:PORT``. ``local_address`` is the bound (host, port) (port 0 = ephemeral).

    intruder_check_s : while a peer is served, how often pending connections are accepted
        and closed.
    """

    def __init__(
        self,
        host: str,
        port: int,
        *,
        url: str | None = None,
        send_timeout_s: float = 1.0,
        intruder_check_s: float = 0.1,
    ):
        super().__init__(url or f"tcpin:{host}:{port}", send_timeout_s)
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._listener.bind((host, port))
            self._listener.listen(4)
        except OSError as exc:
            self._listener.close()
            raise TransportError(f"{self.url}: cannot listen on TCP {host}:{port}: {exc}") from exc
        self._listener.setblocking(False)
        self.local_address = self._listener.getsockname()
        self._intruder_check_ns = int(intruder_check_s * 1e9)
        self._next_check_ns = 0

    # -- connections

    def _accept_pending(self) -> None:
        """Accept every pending connection: serve the first if free, refuse the rest."""
        while True:
            try:
                conn, addr = self._listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            if self._conn is None:
                self._serve(conn, addr)
            else:
                self.foreign_peer += 1
                conn.close()

    def wait_for_peer(self, timeout_s: float) -> bool:
        """Block until a client is served (True) or ``timeout_s`` passes (False)."""
        deadline = time.monotonic() + timeout_s
        while self._conn is None:
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            select.select((self._listener,), (), (), left)
            self._accept_pending()
        return True

    # -- I/O

    def send(self, data: bytes) -> bool:
        conn = self._conn
        if conn is None:
            if self.closed:
                raise TransportError(f"{self.url}: send after close")
            self._accept_pending()
            conn = self._conn
            if conn is None:
                self.dropped += 1
                return False
        return self._send_on(conn, data)

    def recv(self, timeout_s: float) -> bytes | None:
        if self.closed:
            raise TransportError(f"{self.url}: recv after close")
        if self._conn is None:
            if timeout_s > 0:
                select.select((self._listener,), (), (), timeout_s)
            self._accept_pending()
            if self._conn is None:
                return None
            timeout_s = 0.0
        else:
            now = time.monotonic_ns()
            if now >= self._next_check_ns:
                self._next_check_ns = now + self._intruder_check_ns
                self._accept_pending()
        return self._read(timeout_s)

    def close(self) -> None:
        if not self.closed:
            super().close()
            self._listener.close()


class TcpClientTransport(_TcpTransport):
    """``tcp:HOST:PORT``: dials now and then every ``retry_interval_s`` until connected."""

    def __init__(
        self,
        host: str,
        port: int,
        *,
        url: str | None = None,
        retry_interval_s: float = 0.05,
        reconnect: bool = True,
        send_timeout_s: float = 1.0,
        connect_timeout_s: float = 0.2,
    ):
        super().__init__(url or f"tcp:{host}:{port}", send_timeout_s)
        if not retry_interval_s > 0:
            raise ValueError(f"retry_interval_s must be > 0, got {retry_interval_s}")
        self._address = (host, port)
        self._retry_ns = int(retry_interval_s * 1e9)
        self._reconnect = reconnect
        self._connect_timeout_s = connect_timeout_s
        self._next_dial_ns = 0
        self._ever_connected = False
        self.dial_attempts = 0
        self._dial()

    def _dial(self) -> bool:
        if self._ever_connected and not self._reconnect:
            return False
        now = time.monotonic_ns()
        if now < self._next_dial_ns:
            return False
        self._next_dial_ns = now + self._retry_ns
        self.dial_attempts += 1
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.settimeout(self._connect_timeout_s)
        try:
            sock.connect(self._address)
        except OSError:
            sock.close()
            return False
        self._ever_connected = True
        self._serve(sock, sock.getpeername())
        return True

    def send(self, data: bytes) -> bool:
        if self.closed:
            raise TransportError(f"{self.url}: send after close")
        if self._conn is None and not self._dial():
            self.dropped += 1
            return False
        return self._send_on(self._conn, data)  # type: ignore[arg-type]

    def recv(self, timeout_s: float) -> bytes | None:
        if self.closed:
            raise TransportError(f"{self.url}: recv after close")
        if self._conn is None:
            deadline = time.monotonic_ns() + int(max(timeout_s, 0.0) * 1e9)
            while not self._dial():
                if self._ever_connected and not self._reconnect:
                    return None
                now = time.monotonic_ns()
                if now >= deadline:
                    return None
                time.sleep(max(0, min(deadline, self._next_dial_ns) - now) / 1e9)
            timeout_s = max(0.0, (deadline - time.monotonic_ns()) / 1e9)
        return self._read(timeout_s)

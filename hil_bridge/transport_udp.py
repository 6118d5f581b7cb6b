"""UDP transports: ``udpin`` (server) and ``udpout`` (client).

The server binds (127.0.0.1 by default) and serves the first address that sends it a
datagram, as PX4's simulator_mavlink does with its ``_srcaddr``; datagrams from any other
address are counted (``foreign_peer``) and dropped, so nobody can take over a running link.
``release_peer()`` (or ``peer_timeout_s``: silence after which another address may take
over) frees it. Sends before a peer is known are counted in ``dropped``.

The client ``connect``s its socket to the server, so the kernel only delivers the server's
datagrams; an ICMP "port unreachable" (server not up yet) is not an error, just no data.
Datagram sends never block (``MSG_DONTWAIT``): a full socket buffer drops and counts.
``set_spin(s)``: each wait polls for up to ``s`` before sleeping (``hil_bridge.sockets``).
"""

from __future__ import annotations

import socket
import time

from hil_bridge.sockets import TimedReader, send_flags
from hil_bridge.transport import TransportBase, TransportError

_BUFSIZE = 65535


class _UdpTransport(TransportBase):
    """What both ends share: one datagram socket, bound (server) or connected (client)."""

    is_datagram = True

    def __init__(self, url: str, host: str, port: int, recv_buffer_bytes: int, *, server: bool):
        super().__init__(url)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, recv_buffer_bytes)
            if server:
                self._sock.bind((host, port))
            else:
                self._sock.connect((host, port))
        except OSError as exc:
            self._sock.close()
            what = "bind" if server else "reach"
            raise TransportError(f"{self.url}: cannot {what} UDP {host}:{port}: {exc}") from exc
        self.local_address = self._sock.getsockname()
        self._reader = TimedReader(self._sock)
        self._flags = send_flags()

    def fileno(self) -> int:
        """The socket's descriptor, for ``select``/``poll`` over several links."""
        return self._sock.fileno()

    def set_spin(self, spin_s: float) -> None:
        """Poll for up to ``spin_s`` before sleeping in a wait (``hil_bridge.sockets``)."""
        self._reader.set_spin(spin_s)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._sock.close()


class UdpServerTransport(_UdpTransport):
    """``udpin:HOST:PORT``. ``local_address`` is the bound (host, port) (port 0 = ephemeral).

    peer_timeout_s : after this much silence from the peer another address may take over
        (counted as a peer loss then a new peer); None (default) keeps the first peer.
    """

    def __init__(
        self,
        host: str,
        port: int,
        *,
        url: str | None = None,
        peer_timeout_s: float | None = None,
        recv_buffer_bytes: int = 1 << 20,
    ):
        if peer_timeout_s is not None and not peer_timeout_s > 0:
            raise ValueError(f"peer_timeout_s must be > 0 or None, got {peer_timeout_s}")
        super().__init__(url or f"udpin:{host}:{port}", host, port, recv_buffer_bytes, server=True)
        self._peer_timeout_ns = None if peer_timeout_s is None else int(peer_timeout_s * 1e9)
        self._last_heard_ns = 0

    def release_peer(self) -> None:
        """Forget the peer: the next address that sends becomes the peer."""
        self._peer_down()

    def send(self, data: bytes) -> bool:
        peer = self.peer
        if peer is None:
            self.dropped += 1
            return False
        try:
            self._sock.sendto(data, self._flags, peer)
            return True
        except OSError:
            if self.closed:
                raise TransportError(f"{self.url}: send after close") from None
            self.dropped += 1
            return False

    def recv(self, timeout_s: float) -> bytes | None:
        try:
            got = self._reader.recvfrom(_BUFSIZE, timeout_s)
        except OSError:
            if self.closed:
                raise TransportError(f"{self.url}: recv after close") from None
            return None  # ICMP errors reported on the socket: no data
        if got is None:
            return None
        data, addr = got
        peer = self.peer
        if addr != peer:
            if peer is not None and not self._peer_silent():
                self.foreign_peer += 1
                return None
            if peer is not None:
                self._peer_down()
            self._peer_up(addr)
        if self._peer_timeout_ns is not None:
            self._last_heard_ns = time.monotonic_ns()
        return data

    def _peer_silent(self) -> bool:
        t = self._peer_timeout_ns
        return t is not None and time.monotonic_ns() - self._last_heard_ns > t


class UdpClientTransport(_UdpTransport):
    """``udpout:HOST:PORT``: the server is the peer from the start."""

    def __init__(
        self, host: str, port: int, *, url: str | None = None, recv_buffer_bytes: int = 1 << 20
    ):
        super().__init__(
            url or f"udpout:{host}:{port}", host, port, recv_buffer_bytes, server=False
        )
        self._peer_up(self._sock.getpeername())

    def send(self, data: bytes) -> bool:
        try:
            self._sock.send(data, self._flags)
            return True
        except OSError:
            if self.closed:
                raise TransportError(f"{self.url}: send after close") from None
            self.dropped += 1  # refused (server not up) or buffer full
            return False

    def recv(self, timeout_s: float) -> bytes | None:
        try:
            return self._reader.recv(_BUFSIZE, timeout_s)
        except OSError:
            if self.closed:
                raise TransportError(f"{self.url}: recv after close") from None
            return None  # ECONNREFUSED: the server is not up (yet)

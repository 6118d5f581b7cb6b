"""UDP transports: ``udpin`` (server) and ``udpout`` (client).

The server binds (127.0.0.1 by default) and serves the first address that sends it a
datagram (that ``accept_peer`` approves, when set), as PX4's simulator_mavlink does with its
``_srcaddr``; then it ``connect()``s to it, so the kernel drops every other address's
datagrams before they reach the flight (counted as ``foreign_peer`` through a second socket
on the port), and nobody can take over a running link before ``peer_timeout_s`` of silence.
Sends before a peer is known are counted in ``dropped``.

The client ``connect``s its socket to the server, so the kernel only delivers the server's
datagrams; an ICMP "port unreachable" (server not up yet) is not an error, just no data.
Datagram sends never block (``MSG_DONTWAIT``): a full socket buffer drops and counts.
``set_spin(s)``: each wait polls for up to ``s`` before sleeping (``hil_bridge.sockets``).
"""

from __future__ import annotations

import contextlib
import select
import socket
import struct
import time
from collections.abc import Callable

from hil_bridge.sockets import TimedReader, send_flags
from hil_bridge.transport import TransportBase, TransportError

_BUFSIZE = 65535
_SO_MEMINFO = 55  # Linux: socket memory figures, the last one the drop count
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux: arrival time of a datagram
_TIMESPEC = struct.Struct("@qq")
_TS_SPACE = socket.CMSG_SPACE(_TIMESPEC.size)
_DOOR_BUFFER_BYTES = 1 << 16  # strangers may fill this; the kernel drops (and counts) the rest
_DOOR_BATCH = 64  # candidate datagrams looked at in one wait while the peer is silent
_DOOR_DRAIN = 1 << 16  # at most this many waiting strangers counted per look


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
    accept_peer : None, or ``f(datagram) -> bool``: only a datagram it approves makes its
        sender the peer (``hil_bridge.link.MavLink`` sets it: a valid HIL frame of the
        expected system); refused ones count as ``foreign_peer``.

    Once the peer is known the socket is ``connect()``-ed to it, so the kernel delivers only
    the peer's datagrams to it: strangers cost the flight nothing, at any rate. A second
    socket on the same port (the "door", bound while both briefly allow address reuse)
    receives everyone else's; it is only read while no peer is served or the peer has been
    silent for ``peer_timeout_s`` (what it held from before is refused: only a datagram sent
    after the silence can make a new peer), and ``foreign_peer`` adds what it holds and what
    the kernel dropped for it (``SO_MEMINFO``) when read.
    """

    def __init__(
        self,
        host: str,
        port: int,
        *,
        url: str | None = None,
        peer_timeout_s: float | None = None,
        recv_buffer_bytes: int = 1 << 20,
        accept_peer: Callable[[bytes], bool] | None = None,
    ):
        if peer_timeout_s is not None and not peer_timeout_s > 0:
            raise ValueError(f"peer_timeout_s must be > 0 or None, got {peer_timeout_s}")
        super().__init__(url or f"udpin:{host}:{port}", host, port, recv_buffer_bytes, server=True)
        self._peer_timeout_ns = None if peer_timeout_s is None else int(peer_timeout_s * 1e9)
        self._last_heard_ns = 0
        self.accept_peer = accept_peer
        self._door: socket.socket | None = None
        self._door_drops0 = 0
        self._heard_wall_ns = 0  # wall clock of the peer's last datagram (door timestamps)

    # -- who is the peer ---------------------------------------------------------------------
    @property
    def foreign_peer(self) -> int:
        """Datagrams refused: counted here, waiting at the door, dropped by the kernel there."""
        door = self._door
        if door is not None and not self.closed:
            self._drain_door()
            self._foreign += _kernel_drops(door) - self._door_drops0
            self._door_drops0 = _kernel_drops(door)
        return self._foreign

    @foreign_peer.setter
    def foreign_peer(self, value: int) -> None:
        self._foreign = value

    def _open_door(self) -> None:
        host, port = self.local_address[:2]
        sock = self._sock
        door = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            door.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            door.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _DOOR_BUFFER_BYTES)
            door.bind((host, port))
        except OSError:
            door.close()
            return  # no door: strangers are not counted, the flight is still filtered
        finally:  # nobody else may bind the port from now on
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 0)
        door.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 0)
        with contextlib.suppress(OSError):
            door.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        door.setblocking(True)
        self._door = door
        self._door_drops0 = _kernel_drops(door)

    def _adopt(self, addr: object) -> None:
        if self.peer is not None:
            self._peer_down()
        self._sock.connect(addr)  # the kernel filters from now on
        if self._door is None:
            self._open_door()
        self._peer_up(addr)

    def _offer(self, data: bytes, addr: object) -> bytes | None:
        """A datagram from someone who is not the peer: it becomes the peer (data returned)
        when none is served or the peer is silent, and ``accept_peer`` approves."""
        if self.peer is not None and not self._peer_silent():
            self._foreign += 1
            return None
        accept = self.accept_peer
        if accept is not None and not accept(data):
            self._foreign += 1
            return None
        self._adopt(addr)
        self._last_heard_ns = time.monotonic_ns()
        self._heard_wall_ns = time.time_ns()
        return data

    def _door_read(self) -> tuple[bytes, object, int] | None:
        """One waiting datagram of the door: (data, address, kernel arrival time [ns, wall
        clock]; 0 when the kernel gave none), or None."""
        try:
            data, anc, _, addr = self._door.recvmsg(  # type: ignore[union-attr]
                _BUFSIZE, _TS_SPACE, self._flags)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            return None
        t = 0
        for level, kind, raw in anc:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(raw) >= 16:
                sec, nsec = _TIMESPEC.unpack_from(raw)
                t = sec * 1_000_000_000 + nsec
        return data, addr, t

    def _drain_door(self) -> None:
        for _ in range(_DOOR_DRAIN):
            got = self._door_read()
            if got is None:
                return
            if got[1] != self.peer:
                self._foreign += 1

    def _from_door(self, timeout_s: float) -> bytes | None:
        """Wait on both sockets (the peer is silent or released): the old peer coming back,
        or a stranger asking to become the peer."""
        sock, door = self._sock, self._door
        r, _, _ = select.select((sock, door), (), (), max(0.0, timeout_s))
        if sock in r:
            got = self._reader.recvfrom(_BUFSIZE, 0.0)
            if got is not None:
                data, addr = got
                if addr == self.peer:
                    self._last_heard_ns = time.monotonic_ns()
                    return data
                return self._offer(data, addr)
        if door in r:
            silent_since = self._heard_wall_ns + (self._peer_timeout_ns or 0)
            for _ in range(_DOOR_BATCH):
                got = self._door_read()
                if got is None:
                    break
                data, addr, arrived = got
                if self.peer is not None and arrived and arrived <= silent_since:
                    self._foreign += 1  # sent while the peer still spoke: not a candidate
                    continue
                data = self._offer(data, addr)
                if data is not None:
                    return data
        return None

    # -- traffic -----------------------------------------------------------------------------
    def send(self, data: bytes) -> bool:
        if self.peer is None:
            self.dropped += 1
            return False
        try:
            self._sock.send(data, self._flags)  # connected to the peer
            return True
        except OSError:
            if self.closed:
                raise TransportError(f"{self.url}: send after close") from None
            self.dropped += 1
            return False

    def recv(self, timeout_s: float) -> bytes | None:
        try:
            if self._door is not None and (self.peer is None or self._peer_silent()):
                return self._from_door(timeout_s)
            got = self._reader.recvfrom(_BUFSIZE, timeout_s)
        except OSError:
            if self.closed:
                raise TransportError(f"{self.url}: recv after close") from None
            return None  # ICMP errors reported on the socket: no data
        if got is None:
            return None
        data, addr = got
        if addr != self.peer:  # only before the first peer: the socket is not connected yet
            return self._offer(data, addr)
        if self._peer_timeout_ns is not None:
            self._last_heard_ns = time.monotonic_ns()
            self._heard_wall_ns = time.time_ns()
        return data

    def _peer_silent(self) -> bool:
        t = self._peer_timeout_ns
        return t is not None and time.monotonic_ns() - self._last_heard_ns > t

    def close(self) -> None:
        if not self.closed and self._door is not None:
            self._door.close()
        super().close()


def _kernel_drops(sock: socket.socket) -> int:
    """Datagrams the kernel dropped for ``sock`` (its buffer full); 0 where unknown."""
    try:
        return struct.unpack_from("9I", sock.getsockopt(socket.SOL_SOCKET, _SO_MEMINFO, 36))[8]
    except (OSError, struct.error):
        return 0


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

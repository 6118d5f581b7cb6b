"""One transport interface for every HIL link, and the URL factory.

A transport moves bytes: ``send(data) -> bool`` (False when the bytes could not be handed to
the OS: no peer yet, peer lost, buffer full; counted in ``dropped``), ``recv(timeout_s) ->
bytes | None`` (waits at most ``timeout_s``; None when nothing arrived or only traffic that
was dropped, e.g. from a foreign address), ``close()``. MAVLink framing lives above
(``hil_bridge.link``).

Every transport also has: ``url``; ``is_datagram`` (each ``recv`` returns whole messages:
UDP, memory); ``peer`` (the address served, or None); ``generation`` (increments each time
a new peer is served, so the link above resets its parser and its peer lock);
``peer_connects``, ``peer_losses``, ``foreign_peer`` (datagrams from another address, or
connections refused while a peer is served) and ``dropped``; ``on_peer_lost`` and
``on_peer_connected``, optional callbacks taking the peer address. UDP and serial
transports also have ``fileno()`` for ``select``/``poll`` over several links (a TCP
server's descriptor changes with each peer, so it has none).

Connection strings follow pymavlink's ``mavutil`` spellings (see ``ACCEPTED_FORMS``). An
unknown or malformed string raises ``ValueError`` listing the accepted forms; nothing is
ever guessed to be a serial port. Default bind address is 127.0.0.1.
"""

from __future__ import annotations

import dataclasses
import re
import select
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

DEFAULT_HOST = "127.0.0.1"
DEFAULT_BAUD = 921600

ACCEPTED_FORMS = """accepted link forms:
  udpin:HOST:PORT    UDP server: serves the first peer that sends (the plant; PX4 uses 14560)
  udpin:PORT         the same on 127.0.0.1
  udp:HOST:PORT      same as udpin (pymavlink's spelling)
  udpout:HOST:PORT   UDP client: sends to the server (the vehicle)
  tcpin:HOST:PORT    TCP server, one peer at a time (the plant; PX4 uses 4560)
  tcpin:PORT         the same on 127.0.0.1
  tcp:HOST:PORT      TCP client, dials until the server accepts (the vehicle)
  DEVICE,BAUD        serial port, e.g. /dev/ttyACM0,921600 or COM3,921600
  serial:DEVICE,BAUD the same; DEVICE alone means BAUD 921600
  in-memory pair     hil_bridge.memory_pair() (one process; no URL)
MAVSDK's spellings are accepted too and mean the same: udpin://HOST:PORT,
  udpout://HOST:PORT, tcpin://HOST:PORT, tcpout://HOST:PORT (= tcp:), serial:///DEV:BAUD"""


class TransportError(OSError):
    """A transport that cannot be opened or was used after close."""


@runtime_checkable
class Transport(Protocol):
    url: str
    is_datagram: bool
    peer: Any
    generation: int

    def send(self, data: bytes) -> bool: ...

    def recv(self, timeout_s: float) -> bytes | None: ...

    def close(self) -> None: ...


class TransportBase:
    """Shared bookkeeping of the transports (peer tracking and its counters)."""

    is_datagram = False

    def __init__(self, url: str):
        self.url = url
        self.peer: Any = None
        self.generation = 0
        self.peer_connects = 0
        self.peer_losses = 0
        self.foreign_peer = 0
        self.dropped = 0
        self.closed = False
        self.on_peer_lost: Callable[[Any], None] | None = None
        self.on_peer_connected: Callable[[Any], None] | None = None

    @property
    def connected(self) -> bool:
        return self.peer is not None

    def _peer_up(self, peer: Any) -> None:
        self.peer = peer
        self.generation += 1
        self.peer_connects += 1
        cb = self.on_peer_connected
        if cb is not None:
            cb(peer)

    def _peer_down(self) -> None:
        peer = self.peer
        if peer is None:
            return
        self.peer = None
        self.peer_losses += 1
        cb = self.on_peer_lost
        if cb is not None:
            cb(peer)

    def __enter__(self) -> TransportBase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()  # type: ignore[attr-defined]

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.url} peer={self.peer}>"


@dataclasses.dataclass(frozen=True)
class LinkUrl:
    """A parsed connection string: ``scheme`` is udpin, udpout, tcpin, tcp or serial."""

    scheme: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0


def _bad(url: str, why: str) -> ValueError:
    return ValueError(f"link {url!r}: {why}\n{ACCEPTED_FORMS}")


def _host_port(url: str, rest: str, server: bool) -> tuple[str, int]:
    if ":" in rest:
        host, _, port_text = rest.rpartition(":")
    elif server:
        host, port_text = "", rest
    else:
        raise _bad(url, "a client needs HOST:PORT")
    host = host.strip("[]")
    if not host:
        host = DEFAULT_HOST
    if not re.fullmatch(r"[A-Za-z0-9.\-_:]+", host):
        raise _bad(url, f"host {host!r} is not a host name or address")
    if not port_text.isdigit():
        raise _bad(url, f"port {port_text!r} is not a number")
    port = int(port_text)
    if not (0 if server else 1) <= port <= 65535:
        raise _bad(url, f"port {port} out of range ({'0' if server else '1'}..65535)")
    return host, port


_SERIAL_DEVICE = re.compile(r"(/dev/\S+|COM\d+|\\\\\.\\COM\d+)", re.IGNORECASE)


def parse_url(url: str) -> LinkUrl:
    """Parse a connection string (mavutil spellings); ``ValueError`` listing the forms."""
    if not isinstance(url, str) or not url.strip():
        raise _bad(str(url), "empty connection string")
    text = url.strip()
    scheme, sep, rest = text.partition(":")
    scheme_l = scheme.lower()
    if sep and rest.startswith("//"):  # MAVSDK's spelling: scheme://...
        rest = rest[2:]
        if scheme_l == "tcpout":
            scheme_l = "tcp"
        elif scheme_l == "serial":
            device, colon, baud_text = rest.rpartition(":")
            rest = f"{device},{baud_text}" if colon and baud_text.isdigit() else rest
    if sep and scheme_l in ("udpin", "udp", "udpout", "tcpin", "tcp"):
        server = scheme_l in ("udpin", "udp", "tcpin")
        host, port = _host_port(url, rest, server)
        return LinkUrl(scheme={"udp": "udpin"}.get(scheme_l, scheme_l), host=host, port=port)
    if sep and scheme_l == "serial":
        text = rest
    elif sep and not _SERIAL_DEVICE.fullmatch(text.partition(",")[0]):
        raise _bad(url, f"unknown scheme {scheme!r}")
    device, comma, baud_text = text.partition(",")
    if not _SERIAL_DEVICE.fullmatch(device):
        raise _bad(url, f"{device!r} is not a serial device (/dev/..., COMn) nor a known scheme")
    if comma:
        if not baud_text.isdigit() or int(baud_text) <= 0:
            raise _bad(url, f"baud {baud_text!r} is not a positive integer")
        baud = int(baud_text)
    else:
        baud = DEFAULT_BAUD
    return LinkUrl(scheme="serial", device=device, baud=baud)


def mavsdk_url(url: str) -> str:
    """The MAVSDK spelling of any accepted connection string (``udpin:127.0.0.1:14540`` ->
    ``udpin://127.0.0.1:14540``, ``tcp:H:P`` -> ``tcpout://H:P``, ``/dev/ttyACM0,57600`` ->
    ``serial:///dev/ttyACM0:57600``): one spelling rule for every URL option."""
    spec = parse_url(url)
    if spec.scheme == "serial":
        return f"serial://{spec.device}:{spec.baud}"
    scheme = "tcpout" if spec.scheme == "tcp" else spec.scheme
    return f"{scheme}://{spec.host}:{spec.port}"


def open_transport(url: str, **options: Any) -> TransportBase:
    """Open the transport a connection string names (options go to its constructor)."""
    spec = parse_url(url)
    if spec.scheme == "udpin":
        from hil_bridge.transport_udp import UdpServerTransport

        return UdpServerTransport(spec.host, spec.port, url=url, **options)
    if spec.scheme == "udpout":
        from hil_bridge.transport_udp import UdpClientTransport

        return UdpClientTransport(spec.host, spec.port, url=url, **options)
    if spec.scheme == "tcpin":
        from hil_bridge.transport_tcp import TcpServerTransport

        return TcpServerTransport(spec.host, spec.port, url=url, **options)
    if spec.scheme == "tcp":
        from hil_bridge.transport_tcp import TcpClientTransport

        return TcpClientTransport(spec.host, spec.port, url=url, **options)
    from hil_bridge.transport_serial import SerialTransport

    return SerialTransport(spec.device, spec.baud, url=url, **options)


def readable_now(transport: Any) -> Callable[[], bool] | None:
    """() -> True when ``transport``'s socket or port has data waiting (one ``poll`` of its
    file descriptor, about a microsecond); None for a transport without one (memory, TCP)."""
    fileno = getattr(transport, "fileno", None)
    if fileno is None:
        return None
    poller = select.poll()
    poller.register(fileno(), select.POLLIN)
    return lambda: bool(poller.poll(0))

"""A minimal MAVLink link for the ground link, over pymavlink's ``mavutil``.

Temporary: it stands in for ``hil_bridge``'s ``MavLink(open_transport(url), ...)``
(architecture §4) until that lands, and offers the same surface: ``send(msg)``,
``recv(0) -> list`` (garbage counted and skipped, never raised), ``close()``, plus
``fileno()`` so that an idle ``GroundLink.service()`` costs one ``poll`` system call.

URLs follow mavutil: ``udpout:HOST:PORT`` (we send first, replies come back to our source
port: the MAVSDK setup of ``notes/mavsdk.md`` §1) and ``udpin:HOST:PORT`` (we listen and
answer whoever spoke last). Any other scheme is an error naming the URL.

With a ``signing_key`` (32 bytes) every frame sent is signed (MAVLink 2 signing) and
unsigned or badly signed frames received are dropped and counted (``signature_rejects``).
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")  # before mavutil is imported: MAVSDK speaks MAVLink 2

from dataclasses import dataclass

from pymavlink import mavutil

SCHEMES = ("udpout", "udpin")


@dataclass
class TransportCounters:
    """Traffic of one ground transport: frames, bytes, garbage, send failures."""

    frames_in: int = 0
    frames_out: int = 0
    bytes_out: int = 0
    bad_frames: int = 0
    signature_rejects: int = 0
    send_errors: int = 0


def _check_url(url: str) -> tuple[str, str, int]:
    if not isinstance(url, str):
        raise ValueError(f"ground link URL {url!r}: must be a string like udpout:127.0.0.1:14540")
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in SCHEMES or not parts[1]:
        allowed = ", ".join(s + ":HOST:PORT" for s in SCHEMES)
        raise ValueError(f"ground link URL {url!r}: expected one of {allowed}")
    try:
        port = int(parts[2])
    except ValueError:
        raise ValueError(f"ground link URL {url!r}: port {parts[2]!r} is not a number") from None
    if not 0 < port < 65536:
        raise ValueError(f"ground link URL {url!r}: port {port} outside 1..65535")
    return parts[0], parts[1], port


class MavutilLink:
    """One MAVLink 2 endpoint for ground software (sysid/compid of the vehicle)."""

    def __init__(
        self, url: str, *, system_id: int, component_id: int, signing_key: bytes | None = None
    ) -> None:
        _check_url(url)
        if signing_key is not None and (
            not isinstance(signing_key, bytes) or len(signing_key) != 32
        ):
            raise ValueError("ground link signing_key: must be 32 bytes (MAVLink 2 secret key)")
        self.url = url
        self._conn = mavutil.mavlink_connection(
            url, source_system=system_id, source_component=component_id, autoreconnect=False
        )
        self._conn.mav.robust_parsing = True  # bad frames come back as MAVLink_bad_data
        if signing_key is not None:
            self._conn.setup_signing(signing_key, sign_outgoing=True)
        self.counters = TransportCounters()

    def fileno(self) -> int:
        return self._conn.port.fileno()

    def send(self, msg) -> None:
        """Pack ``msg`` with this link's sequence number and send it; failures are counted."""
        try:
            buf = msg.pack(self._conn.mav)
            self._conn.mav.seq = (self._conn.mav.seq + 1) % 256
            self._conn.write(buf)
        except OSError:
            self.counters.send_errors += 1
            return
        self.counters.frames_out += 1
        self.counters.bytes_out += len(buf)

    def recv(self, timeout_s: float = 0.0) -> list:
        """Every complete message pending now (``timeout_s`` must be 0: the loop never waits)."""
        if timeout_s != 0.0:
            raise ValueError("MavutilLink.recv: only non-blocking reads (timeout_s=0)")
        out = []
        conn = self._conn
        while True:
            try:
                msg = conn.recv_msg()
            except OSError:
                self.counters.bad_frames += 1
                break
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")):
                    self.counters.signature_rejects += 1
                else:
                    self.counters.bad_frames += 1
                continue
            self.counters.frames_in += 1
            out.append(msg)
        return out

    def close(self) -> None:
        self._conn.close()

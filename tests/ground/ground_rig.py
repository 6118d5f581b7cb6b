"""Loopback test rig of the ground link: a GroundLink with a fake flight core, and a pymavlink
ground station on a UDP socket, driven on a virtual clock (``service(now_s)`` takes the
time, so rates and timeouts are checked without sleeping)."""

from __future__ import annotations

import socket
from collections.abc import Callable

from ground_fakes import FakeVehicle
from pymavlink.dialects.v20 import common as mav

from controller.vehicle.ground_link import GroundLink

GCS_SYSID, GCS_COMPID = 245, 190  # MAVSDK's identity (notes/mavsdk.md §1)


class Gcs:
    """A ground station on a UDP socket: the vehicle's ``udpout`` link points at it."""

    def __init__(self, sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.url = f"udpout:127.0.0.1:{self.port}"
        self.mav = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True
        self.vehicle_addr: tuple[str, int] | None = None
        self.inbox: list = []

    def poll(self) -> list:
        """Every message received since the last poll (also appended to ``inbox``)."""
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except BlockingIOError:
                break
            self.vehicle_addr = addr
            for msg in self.parser.parse_buffer(data) or []:
                out.append(msg)
        self.inbox.extend(out)
        return out

    def send(self, msg) -> None:
        assert self.vehicle_addr is not None, "the vehicle has not spoken yet"
        self.sock.sendto(msg.pack(self.mav), self.vehicle_addr)
        self.mav.seq = (self.mav.seq + 1) % 256

    def send_raw(self, data: bytes) -> None:
        assert self.vehicle_addr is not None
        self.sock.sendto(data, self.vehicle_addr)

    def of_type(self, kind: str, msgs: list | None = None) -> list:
        return [m for m in (self.inbox if msgs is None else msgs) if m.get_type() == kind]

    def statustexts(self, msgs: list | None = None) -> list[str]:
        """STATUSTEXT texts, chunked ones (same non-zero id) joined in chunk order."""
        out, chunks = [], {}
        for m in self.of_type("STATUSTEXT", msgs):
            if m.id == 0:
                out.append(m.text)
            else:
                if m.id not in chunks:
                    chunks[m.id] = []
                    out.append(chunks[m.id])
                chunks[m.id].append((m.chunk_seq, m.text))
        return [t if isinstance(t, str) else "".join(x for _, x in sorted(t)) for t in out]

    def close(self) -> None:
        self.sock.close()


class Rig:
    """GroundLink + FakeVehicle + Gcs on a virtual wall clock stepped by ``run``."""

    def __init__(self, gl: GroundLink, vehicle: FakeVehicle, gcs: Gcs, gcs2: Gcs) -> None:
        self.gl, self.vehicle, self.gcs, self.gcs2 = gl, vehicle, gcs, gcs2
        self.now_s = 1000.0

    def run(self, seconds: float, dt_s: float = 1e-3) -> list:
        """Advance ``seconds`` in ``dt_s`` steps (vehicle step + service); GCS messages."""
        out = []
        for _ in range(max(1, round(seconds / dt_s))):
            self.now_s += dt_s
            self.vehicle.step(dt_s)
            self.gl.service(self.now_s)
            out += self.gcs.poll()
        self.gcs2.poll()
        return out

    def exchange(self, msg, seconds: float = 0.005) -> list:
        """Send ``msg`` from the GCS, run ``seconds``, return what came back."""
        self.gcs.send(msg)
        return self.run(seconds)


def make_rig(**kwargs) -> tuple[Rig, Callable[[], None]]:
    vehicle = kwargs.pop("vehicle", None) or FakeVehicle()
    gcs, gcs2 = Gcs(), Gcs(sysid=255, compid=0)
    gl = GroundLink([gcs.url, gcs2.url], vehicle, **kwargs)
    rig = Rig(gl, vehicle, gcs, gcs2)
    rig.run(0.01)  # the first HEARTBEAT tells the GCS where the vehicle is

    def close() -> None:
        gl.close()
        gcs.close()
        gcs2.close()

    return rig, close


def command_long(command: int, *params: float, confirmation: int = 0, target=(1, 1)):
    p = list(params) + [float("nan")] * (7 - len(params))
    return mav.MAVLink_command_long_message(target[0], target[1], command, confirmation, *p)


def acks(msgs: list, command: int) -> list[int]:
    return [m.result for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == command]

"""Who the UDP server serves: only a sender of a valid HIL frame becomes the peer, the kernel
filters everyone else out once it is known, and a silent peer can be replaced."""

from __future__ import annotations

import socket
import time

from bridge_helpers import actuator, recv_until, sensor

from hil_bridge import MavLink, open_transport
from hil_bridge.codec import Encoder

WAIT_S = 2.0


def _server(**kw):
    srv = open_transport("udpin:127.0.0.1:0", **kw)
    return srv, MavLink(srv, 1, 200)


def _stranger() -> socket.socket:
    return socket.socket(socket.AF_INET, socket.SOCK_DGRAM)


def test_a_stray_datagram_before_the_vehicle_does_not_become_the_peer():
    # GIVEN a plant's UDP server, no peer yet
    srv, plant = _server()
    addr = srv.local_address
    stray = _stranger()
    vehicle = MavLink(open_transport(f"udpout:127.0.0.1:{addr[1]}"), 1, 1)
    try:
        # WHEN a stranger sends garbage and a MAVLink frame that is not of the HIL link first
        stray.sendto(b"\xfd garbage \x00\x01", addr)
        stray.sendto(Encoder(1, 1).encode(_param_request()), addr)
        assert plant.recv(0.2) == [] and srv.peer is None
        # THEN it is refused and counted; the vehicle's first HIL frame makes it the peer
        assert vehicle.send(actuator(0))
        assert [a.t_us for a in recv_until(plant, 1)] == [0]
        assert srv.peer == vehicle.transport.local_address
        assert srv.foreign_peer == 2 and srv.peer_connects == 1
    finally:
        stray.close()
        plant.close()
        vehicle.close()


def _param_request():
    from pymavlink.dialects.v20 import common as mavlink

    return mavlink.MAVLink_param_request_list_message(1, 1)


def test_once_the_peer_is_known_the_kernel_keeps_strangers_away_and_they_are_counted():
    # GIVEN a server serving its vehicle
    srv, plant = _server()
    addr = srv.local_address
    vehicle = MavLink(open_transport(f"udpout:127.0.0.1:{addr[1]}"), 1, 1)
    flood = _stranger()
    try:
        vehicle.send(actuator(0))
        assert len(recv_until(plant, 1)) == 1
        # WHEN a stranger sends 20,000 datagrams (valid HIL frames among them)
        frame = Encoder(1, 1).actuator(actuator(5))
        for k in range(20_000):
            flood.sendto(frame if k % 2 else b"x" * 40, addr)
        # THEN the server's socket holds none of them: a read finds nothing at once
        t0 = time.perf_counter()
        assert plant.recv(0.0) == [] and not plant.had_data
        assert time.perf_counter() - t0 < 0.05
        # AND the vehicle's next frame is the next thing read; every stranger is counted
        vehicle.send(actuator(1))
        assert [a.t_us for a in recv_until(plant, 1)] == [1]
        assert srv.foreign_peer == 20_000
        assert srv.peer == vehicle.transport.local_address and srv.peer_connects == 1
        assert plant.send(sensor(2000)) and len(recv_until(vehicle, 1)) == 1
    finally:
        flood.close()
        plant.close()
        vehicle.close()


def test_a_restarted_vehicle_becomes_the_peer_after_the_silence_but_garbage_does_not():
    # GIVEN a server with a 0.1 s peer timeout serving vehicle 1
    srv, plant = _server(peer_timeout_s=0.1)
    port = srv.local_address[1]
    v1 = MavLink(open_transport(f"udpout:127.0.0.1:{port}"), 1, 1)
    v2 = MavLink(open_transport(f"udpout:127.0.0.1:{port}"), 1, 1)
    try:
        v1.send(actuator(0))
        assert len(recv_until(plant, 1)) == 1
        v2.send(actuator(1))  # while vehicle 1 is not silent: refused
        assert recv_until(plant, 1, 0.05) == []
        time.sleep(0.15)
        # WHEN vehicle 1 has been silent 0.15 s and garbage comes from vehicle 2's address
        v2.transport.send(b"not mavlink at all")
        assert recv_until(plant, 1, 0.1) == [] and srv.peer == v1.transport.local_address
        # THEN only its valid HIL frame makes vehicle 2 the peer (a new generation)
        v2.send(actuator(2))
        assert [a.t_us for a in recv_until(plant, 1)] == [2]
        assert srv.peer == v2.transport.local_address
        assert srv.peer_losses == 1 and srv.peer_connects == 2 and plant.generation == 2
        assert plant.send(sensor(3000)) and len(recv_until(v2, 1)) == 1
        assert srv.foreign_peer == 2
    finally:
        for link in (plant, v1, v2):
            link.close()

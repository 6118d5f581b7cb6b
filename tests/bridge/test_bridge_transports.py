"""Round trips of the four HIL records over every transport, and the URL factory.

GIVEN a simulator-side and a vehicle-side MavLink on a transport pair
WHEN the simulator sends a sensor frame (with GPS and truth) and the vehicle answers
THEN each side receives exactly the records sent (float32 aside), and the counters agree.
"""

from __future__ import annotations

import socket
import time

import pytest
from bridge_helpers import actuator, decode, gps, recv_until, sensor, truth

from hil_bridge import MavLink, memory_pair, open_transport, parse_url, pty_pair
from hil_bridge.codec import Encoder
from hil_bridge.records import ActuatorFrame, GpsFrame, GroundTruthFrame, SensorFrame
from hil_bridge.transport import ACCEPTED_FORMS

WAIT_S = 2.0


def _round_trip(sim: MavLink, veh: MavLink) -> None:
    s0, v0 = sim.counters.snapshot(), veh.counters.snapshot()
    s, g, t = sensor(1000), gps(1000), truth(1000)
    assert sim.send_many((g, t, s))
    got = recv_until(veh, 3)
    assert [type(x) for x in got] == [GpsFrame, GroundTruthFrame, SensorFrame]
    assert got[2] == decode(Encoder(1, 200).sensor(s))  # the record, float32-rounded
    assert got[0].lat_deg == pytest.approx(g.lat_deg, abs=1e-7)
    assert got[1].q_NB == pytest.approx(t.q_NB, rel=1e-7)
    a = actuator(1000)
    assert veh.send(a)
    back = recv_until(sim, 1)
    assert back == [ActuatorFrame(1000, a.controls, 129, 1)]
    s1, v1 = sim.counters.snapshot(), veh.counters.snapshot()
    assert (s1.frames_out - s0.frames_out, v1.frames_in - v0.frames_in) == (3, 3)
    assert (v1.frames_out - v0.frames_out, s1.frames_in - s0.frames_in) == (1, 1)
    assert s1.bytes_out - s0.bytes_out == v1.bytes_in - v0.bytes_in
    assert v1.parse_errors == 0 and s1.parse_errors == 0


def test_memory_pair_round_trip_and_recv0_returns_at_once():
    # GIVEN an in-memory pair driven by one thread
    a, b = memory_pair()
    sim, veh = MavLink(a, 1, 200), MavLink(b, 1, 1)
    # WHEN the vehicle polls an empty link THEN recv(0) returns at once with nothing
    t0 = time.perf_counter()
    assert veh.recv(0.0) == []
    assert time.perf_counter() - t0 < 0.01
    _round_trip(sim, veh)


def test_udp_round_trip():
    # GIVEN a udpin server and a udpout client on an ephemeral loopback port
    srv = open_transport("udpin:127.0.0.1:0")
    cli = open_transport(f"udpout:127.0.0.1:{srv.local_address[1]}")
    sim, veh = MavLink(srv, 1, 200), MavLink(cli, 1, 1)
    try:
        # WHEN the server has no peer yet THEN its sends are dropped and counted
        assert not sim.send(sensor(1))
        assert sim.counters.snapshot().send_failures == 1
        veh.send(actuator(0))  # the client speaks first: the server learns its address
        assert recv_until(sim, 1)[0].t_us == 0
        _round_trip(sim, veh)
    finally:
        sim.close()
        veh.close()


def test_udp_server_drops_datagrams_from_a_second_address():
    # GIVEN a server serving one client
    srv = open_transport("udpin:127.0.0.1:0")
    port = srv.local_address[1]
    sim = MavLink(srv, 1, 200)
    c1 = MavLink(open_transport(f"udpout:127.0.0.1:{port}"), 1, 1)
    c2 = MavLink(open_transport(f"udpout:127.0.0.1:{port}"), 1, 1)
    try:
        c1.send(actuator(1))
        assert [x.t_us for x in recv_until(sim, 1)] == [1]
        # WHEN another address sends THEN nothing of it gets through and it is counted
        c2.send(actuator(2))
        c1.send(actuator(3))
        assert [x.t_us for x in recv_until(sim, 1)] == [3]
        assert sim.counters.snapshot().foreign_peer == 1
    finally:
        for link in (sim, c1, c2):
            link.close()


def test_link_drops_frames_from_another_system_id():
    # GIVEN a link locked onto system id 1 by its first frame
    a, b = memory_pair()
    sim = MavLink(a, 1, 200)
    v1, v9 = MavLink(b, 1, 1), MavLink(b, 9, 1)
    v1.send(actuator(1))
    assert len(sim.recv(0)) == 1
    # WHEN system 9 sends on the same link THEN it is dropped and counted
    v9.send(actuator(2))
    assert sim.recv(0) == []
    assert sim.counters.snapshot().foreign_sysid == 1


def test_tcp_round_trip_then_peer_loss_then_second_peer():
    # GIVEN a tcpin server and a tcp client
    srv = open_transport("tcpin:127.0.0.1:0")
    port = srv.local_address[1]
    lost: list = []
    srv.on_peer_lost = lost.append
    sim = MavLink(srv, 1, 200)
    cli = open_transport(f"tcp:127.0.0.1:{port}")
    veh = MavLink(cli, 1, 1)
    try:
        assert srv.wait_for_peer(WAIT_S)
        nodelay = srv._conn.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY)
        assert nodelay and cli._conn.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY)
        _round_trip(sim, veh)
        # WHEN the client goes away
        veh.close()
        deadline = time.monotonic() + WAIT_S
        while srv.peer is not None and time.monotonic() < deadline:
            sim.recv(0.05)
        # THEN the server reports the loss (counter, attribute, callback)
        snap = sim.counters.snapshot()
        assert snap.peer_losses == 1 and sim.peer_lost and len(lost) == 1
        # AND a second client is served, from a clean parser and peer lock
        veh2 = MavLink(open_transport(f"tcp:127.0.0.1:{port}"), 2, 1)
        try:
            assert srv.wait_for_peer(WAIT_S)
            veh2.send(actuator(5))
            got = recv_until(sim, 1)
            assert [x.t_us for x in got] == [5] and sim.peer_system_id == 2
            assert sim.send(sensor(6))
            assert [x.t_us for x in recv_until(veh2, 1)] == [6]
            assert sim.counters.snapshot().peer_connects == 2
        finally:
            veh2.close()
    finally:
        sim.close()


def test_tcp_server_refuses_a_second_client_while_serving_one():
    srv = open_transport("tcpin:127.0.0.1:0", intruder_check_s=0.0)
    port = srv.local_address[1]
    sim = MavLink(srv, 1, 200)
    v1 = MavLink(open_transport(f"tcp:127.0.0.1:{port}"), 1, 1)
    try:
        assert srv.wait_for_peer(WAIT_S)
        # GIVEN a second client WHEN it connects and sends
        intruder = socket.create_connection(("127.0.0.1", port), timeout=WAIT_S)
        intruder.sendall(v1.encoder.encode(actuator(99)))
        v1.send(actuator(1))
        # THEN only the served client's frame arrives and the intruder is closed and counted
        assert [x.t_us for x in recv_until(sim, 1)] == [1]
        intruder.settimeout(WAIT_S)
        try:
            closed = intruder.recv(10) == b""
        except ConnectionResetError:  # closed with its frame unread: a reset
            closed = True
        assert closed
        assert sim.counters.snapshot().foreign_peer == 1
        intruder.close()
    finally:
        sim.close()
        v1.close()


def test_tcp_client_dials_until_the_server_appears():
    # GIVEN a free port and a client dialing it (nothing listens yet)
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    cli = open_transport(f"tcp:127.0.0.1:{port}", retry_interval_s=0.02)
    assert not cli.connected and not cli.send(b"x")
    # WHEN the server starts THEN the client connects within a few retry intervals
    srv = open_transport(f"tcpin:127.0.0.1:{port}")
    try:
        assert cli.recv(0.5) is None and cli.connected
        assert srv.wait_for_peer(WAIT_S)
        assert cli.dial_attempts >= 2
    finally:
        cli.close()
        srv.close()


def test_serial_round_trip_over_a_pseudo_terminal():
    # GIVEN a pty: the plant opens the slave as a serial device, the vehicle drives the master
    master = pty_pair()
    plant = MavLink(open_transport(f"{master.slave_path},921600"), 1, 200)
    veh = MavLink(master, 1, 1)
    try:
        assert not plant.transport.is_datagram
        _round_trip(plant, veh)
    finally:
        plant.close()
        veh.close()


def test_serial_stream_split_in_small_chunks_is_reassembled():
    # GIVEN frames written to the pty one byte at a time
    master = pty_pair()
    plant = MavLink(open_transport(f"serial:{master.slave_path},115200"), 1, 200)
    veh = MavLink(master, 1, 1)
    try:
        data = veh.encoder.encode(actuator(11)) + veh.encoder.encode(actuator(12))
        for i in range(len(data)):
            master.send(data[i : i + 1])
        # THEN both frames arrive whole
        assert [x.t_us for x in recv_until(plant, 2)] == [11, 12]
    finally:
        plant.close()
        veh.close()


@pytest.mark.parametrize(
    "url, expect",
    [
        ("udpin:127.0.0.1:14560", ("udpin", "127.0.0.1", 14560)),
        ("udpin:14560", ("udpin", "127.0.0.1", 14560)),
        ("udp:0.0.0.0:14560", ("udpin", "0.0.0.0", 14560)),
        ("udpout:localhost:14560", ("udpout", "localhost", 14560)),
        ("tcpin:4560", ("tcpin", "127.0.0.1", 4560)),
        ("tcp:127.0.0.1:4560", ("tcp", "127.0.0.1", 4560)),
    ],
)
def test_url_factory_accepts_mavutil_spellings(url, expect):
    u = parse_url(url)
    assert (u.scheme, u.host, u.port) == expect


def test_url_factory_parses_serial_device_and_baud():
    assert parse_url("/dev/ttyACM0,921600").device == "/dev/ttyACM0"
    assert parse_url("/dev/ttyACM0,921600").baud == 921600
    assert parse_url("serial:/dev/ttyUSB1").baud == 921600
    assert parse_url("COM3,57600").device == "COM3"


@pytest.mark.parametrize(
    "url, why",
    [
        ("udpbcast:1.2.3.4:5", "unknown scheme"),
        ("ttyACM0", "not a serial device"),
        ("tcp:4560", "HOST:PORT"),
        ("udpin:127.0.0.1:99999", "out of range"),
        ("udpout:127.0.0.1:0", "out of range"),
        ("tcpin:127.0.0.1:http", "not a number"),
        ("/dev/ttyACM0,fast", "baud"),
        ("", "empty"),
    ],
)
def test_bad_urls_raise_an_error_listing_the_accepted_forms(url, why):
    with pytest.raises(ValueError, match=why) as err:
        parse_url(url)
    assert ACCEPTED_FORMS in str(err.value)


def test_memory_pair_wakes_a_waiting_thread():
    # GIVEN a thread blocked in recv(2 s) on one end
    import threading

    a, b = memory_pair()
    got = []
    th = threading.Thread(target=lambda: got.append(b.recv(2.0)))
    th.start()
    time.sleep(0.05)
    t0 = time.perf_counter()
    # WHEN the other end sends THEN the waiter returns with it at once
    a.send(b"hello")
    th.join(2.0)
    assert got == [b"hello"] and time.perf_counter() - t0 < 0.5


def test_memory_pair_counts_overflow_and_peer_close():
    a, b = memory_pair(capacity=2)
    assert a.send(b"1") and a.send(b"2") and not a.send(b"3")
    assert a.dropped == 1
    lost = []
    a.on_peer_lost = lost.append
    b.close()
    assert not a.send(b"4") and a.peer_losses == 1 and lost == [b.url]


def test_udp_server_takes_a_new_peer_after_the_silence_timeout():
    # GIVEN a server with a 50 ms peer timeout, serving client 1
    srv = open_transport("udpin:127.0.0.1:0", peer_timeout_s=0.05)
    port = srv.local_address[1]
    c1 = open_transport(f"udpout:127.0.0.1:{port}")
    c2 = open_transport(f"udpout:127.0.0.1:{port}")
    try:
        c1.send(b"one")
        assert srv.recv(WAIT_S) == b"one"
        c2.send(b"early")
        assert srv.recv(WAIT_S) is None and srv.foreign_peer == 1  # still served: refused
        time.sleep(0.08)
        # WHEN client 1 has been silent longer than the timeout THEN client 2 takes over
        c2.send(b"two")
        assert srv.recv(WAIT_S) == b"two" and srv.peer == c2.local_address
        assert srv.peer_losses == 1 and srv.peer_connects == 2 and srv.generation == 2
    finally:
        for t in (srv, c1, c2):
            t.close()


def test_closed_transport_refuses_use():
    from hil_bridge import TransportError

    t = open_transport("udpin:127.0.0.1:0")
    t.close()
    with pytest.raises(TransportError, match="after close"):
        t.recv(0.0)


def _udp_pair_with_spin(spin_s: float):
    srv = open_transport("udpin:127.0.0.1:0")
    cli = open_transport(f"udpout:127.0.0.1:{srv.local_address[1]}")
    cli.set_spin(spin_s)
    srv.set_spin(spin_s)
    cli.send(b"hello")  # the server learns the client's address
    assert srv.recv(1.0) == b"hello"
    return srv, cli


def test_a_spinning_wait_reads_a_datagram_that_is_already_there():
    # GIVEN a client spinning up to 5 ms and a datagram already waiting in its socket
    srv, cli = _udp_pair_with_spin(0.005)
    try:
        assert srv.send(b"tick 1")
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:  # the loopback delivery is asynchronous
            if cli._reader._poll.poll(0):
                break
        # WHEN it waits with a long timeout
        got = cli.recv(1.0)
        # THEN the datagram is read at once, found by the spin, not by a sleeping read
        assert got == b"tick 1"
        assert cli._reader.spins == 1 and cli._reader.spun_out == 0
    finally:
        srv.close()
        cli.close()


def test_a_wait_longer_than_the_spin_turns_it_off_until_a_short_one():
    # GIVEN a server spinning up to 2 ms and a silent client
    srv, cli = _udp_pair_with_spin(0.002)
    reader = srv._reader
    try:
        # WHEN it waits 30 ms for nothing
        t0 = time.perf_counter()
        assert srv.recv(0.03) is None
        waited = time.perf_counter() - t0
        # THEN it spun its budget, slept the rest of the timeout, and stops spinning
        assert 0.025 <= waited < 0.5
        assert reader.spun_out == 1 and not reader._spinning
        # WHEN the next datagram comes at once  THEN it is read sleeping, and the spin is on
        # again (the peer answers within the budget)
        spins = reader.spins
        cli.send(b"answer")
        assert srv.recv(1.0) == b"answer"
        assert reader._spinning and reader.spins == spins
    finally:
        srv.close()
        cli.close()


def test_a_spin_budget_must_not_be_negative():
    # GIVEN a transport  WHEN a negative spin is asked for  THEN a clear error
    t = open_transport("udpin:127.0.0.1:0")
    try:
        with pytest.raises(ValueError, match="spin_s must be >= 0"):
            t.set_spin(-1e-6)
    finally:
        t.close()


def test_tcp_keeps_its_spin_for_every_connection():
    # GIVEN a TCP server with a spin budget and a client that connects after it was set
    srv = open_transport("tcpin:127.0.0.1:0")
    srv.set_spin(0.001)
    cli = open_transport(f"tcp:127.0.0.1:{srv.local_address[1]}")
    try:
        cli.send(b"x")
        got = None
        deadline = time.monotonic() + 2.0
        while got is None and time.monotonic() < deadline:
            got = srv.recv(0.1)
        # THEN the connection's reader spins with the same budget
        assert got == b"x" and srv._reader.spin_s == pytest.approx(0.001)
    finally:
        srv.close()
        cli.close()

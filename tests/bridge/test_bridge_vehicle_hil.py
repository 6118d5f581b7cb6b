"""The vehicle process on its HIL link: it answers the newest of the sensor frames queued
behind it (a plant in real time), and one whose signing key is not the plant's says so
(stderr and STATUSTEXT), rate-limited."""

from __future__ import annotations

import io
import socket
import threading
import time

from bridge_helpers import sensor

from controller.core.setup import VehicleSetup
from controller.vehicle.process import Vehicle
from hil_bridge import MavLink, open_transport
from hil_bridge.codec import Encoder

PLANT_KEY = bytes.fromhex("a1" * 32)
VEHICLE_KEY = bytes.fromhex("b2" * 32)


def test_a_vehicle_with_another_key_than_the_plant_says_so_once():
    # GIVEN a plant's UDP server signing with its key, a vehicle with another key
    server = MavLink(open_transport("udpin:127.0.0.1:0"), 1, 200, signing=PLANT_KEY)
    out = io.StringIO()
    vehicle = Vehicle(VehicleSetup(), f"udpout:127.0.0.1:{server.transport.local_address[1]}",
                      signing_key=VEHICLE_KEY, out=out)
    runner = threading.Thread(target=lambda: vehicle.run(max_wall_s=30.0), daemon=True)
    try:
        runner.start()
        deadline = time.monotonic() + 20.0
        while server.transport.peer is None:  # its HEARTBEAT (refused: signed otherwise)
            assert time.monotonic() < deadline, "the vehicle never said hello"
            server.recv(0.05)
        # WHEN the plant sends 5 sensor frames, then 5 more a little later
        for burst in range(2):
            for t in range(5):
                server.send(sensor(1000 * (5 * burst + t + 1)))
            deadline = time.monotonic() + 20.0
            while vehicle.link.counters.bad_signature_rejects < 5 * (burst + 1):
                assert time.monotonic() < deadline, "frames did not arrive"
                time.sleep(0.01)
        time.sleep(0.6)  # two looks of the vehicle at its counters after the last frame
    finally:
        vehicle.stop()
        runner.join(10.0)
        vehicle.close()
        server.close()
    # THEN it said once that the frames are signed with another key (not replays), the
    # second burst within the 10 s of the first line staying unsaid; nothing was answered
    said = [line for line in out.getvalue().splitlines() if "refused frames" in line]
    assert len(said) == 1, out.getvalue()
    assert "signed with another key" in said[0] and "replayed" not in said[0]
    assert vehicle.core.t_start_us is None


def test_a_vehicle_behind_a_real_time_plant_answers_the_newest_frame_queued():
    # GIVEN a plant's socket and an armed vehicle dialling it, and 10 sensor frames (ticks
    # 1..10 ms, one datagram each) already queued on the vehicle's socket when it first looks
    plant = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    plant.bind(("127.0.0.1", 0))
    plant.settimeout(10.0)
    vehicle = Vehicle(VehicleSetup(), f"udpout:127.0.0.1:{plant.getsockname()[1]}", arm=True,
                      out=io.StringIO())
    try:
        enc = Encoder(1, 200)
        for t in range(1, 11):
            plant.sendto(enc.encode(sensor(1000 * t)), vehicle.link.transport.local_address)
        # WHEN it flies one tick
        vehicle.run(max_ticks=1, max_wall_s=10.0)
        # THEN that tick answered the newest frame (10 ms), the 9 older ones were skipped
        # and counted, never answered
        answers = []
        while not answers:
            frame, _ = plant.recvfrom(65535)
            if frame[7] == 93:  # HIL_ACTUATOR_CONTROLS (the rest: its HEARTBEAT)
                answers.append(int.from_bytes(frame[10:18], "little"))
        snap = vehicle.link.counters.snapshot()
    finally:
        vehicle.close()
        plant.close()
    assert answers == [10_000]
    assert (snap.skipped_sensor, snap.sensors_answered) == (9, 1)

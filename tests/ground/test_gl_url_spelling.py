"""``--vehicle udpin:127.0.0.1:PORT`` (pymavlink's spelling, as every other URL option) reaches
a running vehicle through MAVSDK, which is handed its own spelling (``udpin://``)."""

from __future__ import annotations

import pytest
from ground_fakes import FakeVehicle
from ground_mavsdk import free_port
from ground_vehicle_thread import VehicleThread

from missions.mavsdk_driver import DriverError, VehicleDriver


@pytest.mark.parametrize("spelling", ["udpin:127.0.0.1:{}", "udpin://127.0.0.1:{}"])
def test_the_runners_driver_connects_with_either_spelling(spelling, tmp_path):
    # GIVEN a vehicle sending to a free port, and the driver told to listen there
    port = free_port()
    fake = FakeVehicle()
    vt = VehicleThread([f"udpout:127.0.0.1:{port}"], fake, fake.step, heartbeat_hz=5.0)
    vt.start()
    try:
        # WHEN the driver connects with the URL as the user typed it
        driver = VehicleDriver(spelling.format(port), log_path=tmp_path / "mavsdk.log")
        # THEN it finds the vehicle, and it speaks MAVSDK's spelling to MAVSDK
        assert driver.url == f"udpin://127.0.0.1:{port}"
        driver.close()
    finally:
        vt.stop()


def test_a_malformed_vehicle_url_is_refused_naming_it():
    with pytest.raises(DriverError, match="udpin:nowhere"):
        VehicleDriver("udpin:nowhere")


def test_a_port_mavsdk_cannot_bind_is_refused_with_the_results_name(tmp_path):
    # GIVEN the port already bound by another socket
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        # WHEN the driver is told to listen there THEN MAVSDK's result is named, not numbered
        with pytest.raises(DriverError, match=r"cannot open udpin://127\.0\.0\.1:\d+: BIND_ERROR$"):
            VehicleDriver(f"udpin:127.0.0.1:{port}", connect_timeout_s=1.0,
                          log_path=tmp_path / "mavsdk.log")

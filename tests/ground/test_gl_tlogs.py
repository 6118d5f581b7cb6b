"""Logs the standard tools read: the HIL tlog and the ground tlog, stamped in simulation time.

GIVEN a 3 s lockstep flight over the in-memory link (it runs faster or slower than real time
depending on the machine), the flight core answering, its ground link serviced every tick
WHEN pymavlink's mavsummarize.py and mavlogdump.py read the two tlogs
THEN they parse without error and the logs span the flight's 3 s of simulation time.
"""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink import mavutil

from controller.core.flight_core import FlightCore
from controller.core.setup import VehicleSetup
from controller.vehicle.ground_link import GroundLink
from plant.model.setup import PlantSetup
from plant.process.memory_flight import run_memory

DURATION_S = 3.0
BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tlogs")
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    core = FlightCore(VehicleSetup())
    core.arm()
    gl = GroundLink([f"udpout:127.0.0.1:{sink.getsockname()[1]}"], core,
                    tlog_path=str(out / "ground.tlog"))
    wall = [0.0]

    def answer(sensor, truth, gps):
        act = core.tick(sensor, truth, gps)
        gl.log_time_us(sensor.t_us)
        wall[0] += 1e-3  # the ground link on a clock of its own: 1 ms per tick
        gl.service(wall[0])
        return act

    try:
        run_memory(PlantSetup(duration_s=DURATION_S), answer, tlog_path=out / "flight.tlog")
    finally:
        gl.close()
        sink.close()
    return out


def _span_s(path: Path, types=None) -> float:
    log = mavutil.mavlink_connection(str(path))
    first = last = None
    while True:
        m = log.recv_match(type=types)
        if m is None:
            break
        if m.get_type() == "BAD_DATA":
            raise AssertionError(f"{path.name}: bad data {m}")
        first = m._timestamp if first is None else first
        last = m._timestamp
    return last - first


def test_the_hil_tlog_spans_the_flights_simulation_time(flight):
    # mavsummarize's own measure (first to last HEARTBEAT / GPS_RAW_INT) and every frame's
    assert _span_s(flight / "flight.tlog", ["HEARTBEAT", "GPS_RAW_INT"]) == pytest.approx(
        DURATION_S, abs=0.1)
    assert _span_s(flight / "flight.tlog") == pytest.approx(DURATION_S, abs=0.1)


def test_the_ground_tlog_is_stamped_in_simulation_time_too(flight):
    # every frame (ATTITUDE at 50 Hz ...); its HEARTBEATs come at 2 Hz of the ground clock
    assert _span_s(flight / "ground.tlog") == pytest.approx(DURATION_S, abs=0.1)


@pytest.mark.parametrize("name", ["flight.tlog", "ground.tlog"])
def test_mavlogdump_parses_each_tlog_without_error(flight, name):
    script = BIN / "mavlogdump.py"
    if not script.exists():
        pytest.skip(f"{script} not installed (pymavlink's scripts)")
    res = subprocess.run([sys.executable, str(script), str(flight / name)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "Traceback" not in res.stderr and "BAD_DATA" not in res.stdout
    assert "HEARTBEAT" in res.stdout


def test_mavsummarize_shows_the_duration_and_the_gps_track(flight):
    script = BIN / "mavsummarize.py"
    if not script.exists():
        pytest.skip(f"{script} not installed (pymavlink's scripts)")
    res = subprocess.run([sys.executable, str(script), str(flight / "ground.tlog"),
                          str(flight / "flight.tlog")], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    times = [line for line in res.stdout.splitlines() if line.startswith("Total time")]
    assert times[:2] == ["Total time (mm:ss):   0:03"] * 2, res.stdout
    # the ground log has GPS_RAW_INT (the HIL log has HIL_GPS, which the tool does not read)
    assert "Travelled from (47.39" in res.stdout

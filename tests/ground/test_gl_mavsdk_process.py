"""Acceptance: the REAL MAVSDK against the vehicle PROCESS (``quadhil vehicle --api``), the
plant process (``quadhil plant``, real time) closing the HIL loop over TCP.

MAVSDK listens (``udpin://``) on a free port, the vehicle sends there (``--api udpout:``).
Everything a runner needs: connect, list all parameters, set one and read it back, refuse
an out-of-range value, upload a mission and follow MISSION_CURRENT progress, arm and see the
armed state and attitude telemetry, start offboard and see the attitude follow the set
point. Both processes are stopped (terminate, then kill) whatever happens.
"""

from __future__ import annotations

import math
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import pytest
from ground_mavsdk import free_port, ground_station, mission_progress, plugins, wait_for
from mavsdk.autopilot import Autopilot
from mavsdk.plugins.mission_raw import MissionItem
from mavsdk.plugins.offboard import Attitude
from mavsdk.plugins.param import ParamError
from mavsdk.plugins.telemetry import FlightMode

from controller.core.parameters import make_param_table
from controller.law.events import MAV_CMD_USER_1, MAV_CMD_USER_3, MAV_FRAME_MISSION

ROOT = Path(__file__).resolve().parents[2]
EST_TOL_DEG = 1.0  # the reported estimate vs the attitude set point, after settling


def quadhil(*args: str, log: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "missions", *args],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=log.open("w"),
    )


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5.0)


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory) -> Iterator[SimpleNamespace]:
    tmp = tmp_path_factory.mktemp("ground_process")
    hil, api = free_port(socket.SOCK_STREAM), free_port(socket.SOCK_DGRAM)
    m = ground_station()
    procs: list[subprocess.Popen] = []
    try:
        m.add_any_connection(f"udpin://127.0.0.1:{api}")
        procs.append(
            quadhil(
                "vehicle",
                "--hil",
                f"tcp:127.0.0.1:{hil}",
                "--api",
                f"udpout:127.0.0.1:{api}",
                "--max-wall-s",
                "120",
                log=tmp / "vehicle.err",
            )
        )
        system = m.first_autopilot(15.0)
        assert system is not None, (tmp / "vehicle.err").read_text()[-2000:]
        procs.append(
            quadhil(
                "plant",
                "--hil",
                f"tcpin:127.0.0.1:{hil}",
                "--mode",
                "realtime",
                "--duration-s",
                "120",
                "--quiet",
                log=tmp / "plant.err",
            )
        )
        yield SimpleNamespace(system=system, tmp=tmp, **plugins(system))
    finally:
        m.destroy()
        for proc in procs:
            stop(proc)


def test_mavsdk_connects_to_the_vehicle_process(vehicle):
    # GIVEN the vehicle process with its ground link on MAVSDK's port
    # THEN MAVSDK sees a connected PX4 autopilot, component 1
    assert vehicle.system.is_connected()
    assert vehicle.system.autopilot_type() == Autopilot.PX4
    assert vehicle.system.component_ids() == [1]


def test_mavsdk_lists_every_parameter_of_the_table(vehicle):
    # GIVEN the controller's parameter table (controller.core.parameters)
    table = make_param_table()
    # WHEN MAVSDK downloads all parameters
    got = vehicle.par.get_all_params()
    # THEN each arrives once with its default, ints as ints and floats as floats
    ints = {p.name: p.value for p in got.int_params}
    floats = {p.name: p.value for p in got.float_params}
    assert set(ints) == {s.name for s in table if s.kind == "int"}
    assert set(floats) == {s.name for s in table if s.kind == "float"}
    for name, value in {**ints, **floats}.items():
        assert math.isclose(value, table.get(name), rel_tol=1e-6), name


def test_mavsdk_sets_a_gain_and_reads_it_back(vehicle):
    # GIVEN the baseline gain ATT_KW
    # WHEN MAVSDK sets it to 17.5
    vehicle.par.set_param_float("ATT_KW", 17.5)
    # THEN MAVSDK reads 17.5 back
    assert vehicle.par.get_param_float("ATT_KW") == 17.5


def test_mavsdk_out_of_range_gain_is_refused(vehicle):
    # GIVEN ATT_KQ with range [0, 20000]
    before = vehicle.par.get_param_float("ATT_KQ")
    # WHEN MAVSDK tries 1e6
    with pytest.raises(ParamError):
        vehicle.par.set_param_float("ATT_KQ", 1e6)
    # THEN the old value stays
    assert vehicle.par.get_param_float("ATT_KQ") == before


def test_mavsdk_arms_and_sees_armed_state_and_attitude(vehicle):
    # GIVEN the plant streaming sensor data
    wait_for(
        lambda: not math.isnan(vehicle.tel.attitude_euler().roll_deg),
        5.0,
        "attitude telemetry (sensor data flowing)",
    )
    # WHEN MAVSDK arms
    vehicle.act.arm()
    # THEN telemetry shows the vehicle armed, hovering level (estimate within 2°)
    wait_for(vehicle.tel.armed, 1.0, "armed in telemetry")
    t0 = vehicle.tel.attitude_euler().timestamp_us
    wait_for(
        lambda: vehicle.tel.attitude_euler().timestamp_us > t0 + 100_000, 2.0, "fresh ATTITUDE"
    )
    e = vehicle.tel.attitude_euler()
    assert abs(e.roll_deg) < 2.0 and abs(e.pitch_deg) < 2.0, e


def test_mavsdk_uploads_a_mission_and_follows_its_progress(vehicle):
    # GIVEN an armed vehicle and two controller events: adaptation on, then a 5° roll step
    vehicle.act.arm()
    wait_for(vehicle.tel.armed, 1.0, "armed in telemetry")
    items = [
        MissionItem(0, MAV_FRAME_MISSION, MAV_CMD_USER_3, 1, 1, 1.0, 0, 0, 0, 200_000, 0, 0, 0),
        MissionItem(1, MAV_FRAME_MISSION, MAV_CMD_USER_1, 0, 1, 5.0, 0, 0, 0, 400_000, 0, 0, 0),
    ]
    with mission_progress(vehicle.mission, 2) as (done, progress):
        # WHEN it is uploaded and started
        vehicle.mission.upload_mission(items)
        vehicle.mission.start_mission()
        # THEN MAVSDK's progress reaches 2 of 2 and the roll follows the step
        assert done.wait(5.0), progress
    wait_for(
        lambda: abs(vehicle.tel.attitude_euler().roll_deg - 5.0) < EST_TOL_DEG,
        2.0,
        "roll at the 5° mission step",
    )


def test_mavsdk_offboard_attitude_is_followed_then_hold(vehicle):
    # GIVEN an armed vehicle
    vehicle.act.arm()
    wait_for(vehicle.tel.armed, 1.0, "armed in telemetry")
    yaw = vehicle.tel.attitude_euler().yaw_deg
    # WHEN MAVSDK streams an attitude set point (pitch -6°, heading kept) and starts offboard
    vehicle.offb.set_attitude(Attitude(0.0, -6.0, yaw, 0.5))
    vehicle.offb.start()
    # THEN the vehicle is in OFFBOARD and its attitude settles on the set point
    wait_for(lambda: vehicle.tel.flight_mode() == FlightMode.OFFBOARD, 1.0, "OFFBOARD")
    wait_for(
        lambda: (
            abs(vehicle.tel.attitude_euler().pitch_deg + 6.0) < EST_TOL_DEG
            and abs(vehicle.tel.attitude_euler().roll_deg) < EST_TOL_DEG
        ),
        2.0,
        "attitude at the offboard set point",
    )
    # AND stopping offboard leaves it in HOLD
    vehicle.offb.stop()
    wait_for(lambda: vehicle.tel.flight_mode() == FlightMode.HOLD, 1.0, "HOLD")

"""The ground link against the REAL MAVSDK (mavsdk 4.1, ctypes core from PyPI).

A vehicle thread (GroundLink + fake core whose attitude follows the offboard set point with a
first-order response, τ = 0.1 s) talks to MAVSDK over loopback UDP on a free port, MAVSDK
listening (``udpin://``), the vehicle sending (``udpout:``), as notes/mavsdk.md §1 recommends.
One connection serves the module; every test waits with a timeout; the Mavsdk object is
destroyed and the thread stopped at the end.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from types import SimpleNamespace

import pytest
from ground_fakes import SPECS, FakeVehicle, quat_from_euler
from ground_mavsdk import mavsdk_on_vehicle_thread, mission_progress, plugins, wait_for
from mavsdk.autopilot import Autopilot
from mavsdk.plugins.mission_raw import MissionItem
from mavsdk.plugins.offboard import Attitude, AttitudeRate
from mavsdk.plugins.param import ParamError
from mavsdk.plugins.telemetry import FlightMode
from mavsdk.vehicle import Vehicle

from controller.core.vehicle_api import MODE_HOLD, MODE_OFFBOARD
from controller.law.events import MAV_CMD_USER_1, MAV_CMD_USER_3, MAV_FRAME_MISSION


@pytest.fixture(scope="module")
def link() -> Iterator[SimpleNamespace]:
    fake = FakeVehicle(tau_s=0.1)
    with mavsdk_on_vehicle_thread(fake, fake.step) as (m, system, vt):
        yield SimpleNamespace(m=m, system=system, vt=vt, **plugins(system))


def core(link, fn):
    """Read the fake core under the vehicle thread's lock."""
    with link.vt.lock:
        return fn(link.vt.vehicle)


def test_mavsdk_discovers_a_px4_multicopter(link):
    # GIVEN the vehicle heartbeating at 5 Hz
    # THEN MAVSDK sees a connected PX4 multicopter with one autopilot component
    assert link.system.is_connected()
    assert link.system.autopilot_type() == Autopilot.PX4
    assert link.system.vehicle_type() == Vehicle.MULTICOPTER
    assert link.system.component_ids() == [1]


def test_mavsdk_lists_all_parameters_with_their_types_and_values(link):
    # GIVEN the core's parameter table
    want = core(link, lambda v: v.params.values())
    # WHEN MAVSDK downloads all parameters
    got = link.par.get_all_params()
    # THEN every parameter arrives once, ints as ints (byte-wise), floats as floats
    ints = {p.name: p.value for p in got.int_params}
    floats = {p.name: p.value for p in got.float_params}
    assert set(ints) == {s.name for s in SPECS if s.kind == "int"}
    assert set(floats) == {s.name for s in SPECS if s.kind == "float"}
    for name, value in {**ints, **floats}.items():
        assert math.isclose(value, want[name], rel_tol=1e-6), name


def test_mavsdk_sets_a_float_parameter_and_reads_it_back(link):
    # GIVEN MRAC_GAMMA in [0, 100]
    # WHEN MAVSDK sets it to 12.5
    link.par.set_param_float("MRAC_GAMMA", 12.5)
    # THEN MAVSDK reads 12.5 back and the core holds it and was told
    assert link.par.get_param_float("MRAC_GAMMA") == 12.5
    assert core(link, lambda v: v.params.get("MRAC_GAMMA")) == 12.5
    assert core(link, lambda v: v.count("params_changed")) >= 1


def test_mavsdk_sets_an_int_parameter_and_reads_it_back(link):
    # GIVEN PULSE_COUNT (int, byte-wise on the wire)
    link.par.set_param_int("PULSE_COUNT", 4001)
    # THEN 4001 comes back (a cast encoding would give 1165627392)
    assert link.par.get_param_int("PULSE_COUNT") == 4001
    assert core(link, lambda v: v.params.get("PULSE_COUNT")) == 4001


def test_mavsdk_out_of_range_set_is_refused_and_the_value_kept(link):
    # GIVEN ATT_P_ROLL with range [0, 40]
    before = link.par.get_param_float("ATT_P_ROLL")
    # WHEN MAVSDK tries 1000
    with pytest.raises(ParamError):
        link.par.set_param_float("ATT_P_ROLL", 1000.0)
    # THEN the vehicle keeps the old value and MAVSDK reads it back
    assert link.par.get_param_float("ATT_P_ROLL") == before
    assert core(link, lambda v: v.params.get("ATT_P_ROLL")) == before


def test_mavsdk_arms_and_sees_the_armed_state_and_attitude(link):
    # GIVEN a disarmed, level vehicle (q = 1, 0, 0, 0)
    link.act.disarm()
    wait_for(lambda: not link.tel.armed(), 1.0, "disarmed in telemetry")
    # WHEN MAVSDK arms
    link.act.arm()
    # THEN telemetry shows it armed (from the extra HEARTBEAT) and a level attitude
    wait_for(link.tel.armed, 1.0, "armed in telemetry")
    q0 = link.tel.attitude_quaternion()
    wait_for(
        lambda: link.tel.attitude_quaternion().timestamp_us > q0.timestamp_us,
        1.0,
        "fresh ATTITUDE_QUATERNION",
    )
    q = link.tel.attitude_quaternion()
    e = link.tel.attitude_euler()
    assert (q.w, q.x, q.y, q.z) == (1.0, 0.0, 0.0, 0.0)
    assert (e.roll_deg, e.pitch_deg, e.yaw_deg) == (0.0, 0.0, 0.0)
    assert core(link, lambda v: v.armed)


def test_mavsdk_uploads_a_mission_and_follows_its_progress(link):
    # GIVEN three controller events at mission times 0.3, 0.6, 0.9 s (armed anew: time 0)
    link.act.disarm()
    items = [
        MissionItem(
            i,
            MAV_FRAME_MISSION,
            MAV_CMD_USER_3 if i == 1 else MAV_CMD_USER_1,
            1 if i == 0 else 0,
            1,
            1.0 if i == 1 else 5.0 * i,
            0.0,
            0.0,
            0.0,
            300_000 * (i + 1),
            0,
            0.0,
            0,
        )
        for i in range(3)
    ]
    with mission_progress(link.mission, 3) as (done, progress):
        link.mission.upload_mission(items)
        downloaded = link.mission.download_mission()
        link.act.arm()
        # WHEN the mission is started
        link.mission.start_mission()
        # THEN MAVSDK's progress (MISSION_ITEM_REACHED / MISSION_CURRENT) climbs to 3 of 3
        assert done.wait(5.0), f"mission progress stuck at {progress}"
    currents = [c for c, total in progress if total == 3]
    assert currents == sorted(currents) and {1, 2, 3} <= set(currents)
    assert [(d.command, d.x, d.param1) for d in downloaded] == [
        (i.command, i.x, i.param1) for i in items
    ]
    assert core(link, lambda v: v.adaptive)  # item 1 switched the adaptation on


def test_mavsdk_offboard_attitude_set_point_arrives_and_the_attitude_follows(link):
    # GIVEN an armed vehicle and an attitude set point roll 10°, pitch -5°, yaw 30°
    link.act.arm()
    link.offb.set_attitude(Attitude(10.0, -5.0, 30.0, 0.6))
    # WHEN offboard is started
    link.offb.start()
    # THEN the vehicle is in OFFBOARD with that quaternion (ZYX) as its set point
    wait_for(lambda: link.tel.flight_mode() == FlightMode.OFFBOARD, 1.0, "OFFBOARD in telemetry")
    sp = core(link, lambda v: v.setpoint)
    want = quat_from_euler(math.radians(10.0), math.radians(-5.0), math.radians(30.0))
    assert all(math.isclose(a, b, abs_tol=1e-6) for a, b in zip(sp.q_NB_sp, want))
    assert math.isclose(sp.thrust, 0.6, abs_tol=1e-6)
    assert core(link, lambda v: v.mode) == MODE_OFFBOARD
    # AND after 10 τ the reported attitude is the set point within 0.05°
    time.sleep(1.0)
    e = link.tel.attitude_euler()
    for got, ref in zip((e.roll_deg, e.pitch_deg, e.yaw_deg), (10.0, -5.0, 30.0)):
        assert abs(got - ref) < 0.05


def test_mavsdk_offboard_rate_set_point_arrives_in_rad_s(link):
    # GIVEN offboard running, then a body-rate set point of 45°/s yaw
    link.act.arm()
    link.offb.set_attitude(Attitude(0.0, 0.0, 0.0, 0.5))
    link.offb.start()
    link.offb.set_attitude_rate(AttitudeRate(0.0, 0.0, 45.0, 0.5))
    # THEN the core receives body rates in rad/s and no attitude
    wait_for(
        lambda: core(link, lambda v: v.setpoint.omega_B_sp_rad_s is not None),
        1.0,
        "a rate set point at the core",
    )
    sp = core(link, lambda v: v.setpoint)
    assert sp.q_NB_sp is None
    assert all(
        math.isclose(a, b, abs_tol=1e-6)
        for a, b in zip(sp.omega_B_sp_rad_s, (0.0, 0.0, math.radians(45.0)))
    )


def test_mavsdk_offboard_stop_goes_to_hold(link):
    # GIVEN offboard running
    link.act.arm()
    link.offb.set_attitude(Attitude(0.0, 0.0, 0.0, 0.5))
    link.offb.start()
    # WHEN MAVSDK stops offboard
    link.offb.stop()
    # THEN the vehicle is in HOLD and telemetry says so
    wait_for(lambda: link.tel.flight_mode() == FlightMode.HOLD, 1.0, "HOLD in telemetry")
    assert core(link, lambda v: v.mode) == MODE_HOLD

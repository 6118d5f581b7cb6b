"""End to end: the REAL MAVSDK flies the real flight core over the ground link, the PyBullet
plant closing the loop (one plant tick and one ``FlightCore.step`` per millisecond of wall
time, in one thread with ``GroundLink.service``, as the vehicle process runs them).

Checked against the plant's true attitude, not only against what the vehicle reports. The
closed loop hovers with a standing tilt of about 1° (estimator bias), so the truth is checked
by the change a set point makes, the reported estimate by its value.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from types import SimpleNamespace

import pytest
from ground_mavsdk import mavsdk_on_vehicle_thread, mission_progress, plugins, wait_for
from mavsdk.plugins.mission_raw import MissionItem
from mavsdk.plugins.offboard import Attitude
from mavsdk.plugins.telemetry import FlightMode

from controller.core.flight_core import FlightCore
from controller.core.setup import VehicleSetup
from controller.core.vehicle_api import MODE_HOLD
from controller.law.events import MAV_CMD_USER_1, MAV_CMD_USER_3, MAV_FRAME_MISSION
from controller.vehicle.ground_link_telemetry import euler_zyx
from plant.model.setup import PlantSetup
from plant.physics.simulator import Simulator

STEP_TOL_DEG = 1.0  # true attitude change vs the commanded change, after 1 s of settling
EST_TOL_DEG = 0.5  # the reported estimate vs the set point the controller tracks


class Flight:
    """Plant + flight core stepped once per call (1 ms of simulation time)."""

    def __init__(self) -> None:
        self.sim = Simulator(PlantSetup(seed=11, start="hover", start_height_m=1.5))
        self.core = FlightCore(VehicleSetup())

    def tick(self, _dt_s: float) -> None:
        sensor, gps, truth = self.sim.frames()
        self.sim.advance(self.core.tick(sensor, truth, gps))

    def true_euler_deg(self) -> tuple[float, float, float]:
        return tuple(math.degrees(a) for a in euler_zyx(self.sim.state.q_NB))


@pytest.fixture(scope="module")
def flight() -> Iterator[SimpleNamespace]:
    f = Flight()
    try:
        with mavsdk_on_vehicle_thread(f.core, f.tick) as (_m, system, vt):
            yield SimpleNamespace(f=f, vt=vt, **plugins(system))
    finally:
        f.sim.close()


def mission_time_s(f: Flight) -> float:
    start = f.core.t_start_us
    return -1.0 if start is None else (f.core.t_us - start) * 1e-6


def locked(flight, fn):
    with flight.vt.lock:
        return fn(flight.f)


def test_mavsdk_reads_and_sets_the_flight_cores_gains(flight):
    # GIVEN the flight core's parameter table
    n = locked(flight, lambda f: len(f.core.params))
    # WHEN MAVSDK lists all parameters and sets the baseline gain k_q (ATT_KQ) to 160
    got = flight.par.get_all_params()
    flight.par.set_param_float("ATT_KQ", 160.0)
    # THEN all are listed, and the core's baseline law flies the new gain from the next tick
    assert len(got.int_params) + len(got.float_params) == n
    wait_for(lambda: locked(flight, lambda f: f.core.law.k_q) == 160.0, 1.0, "k_q rebuilt")
    assert flight.par.get_param_float("ATT_KQ") == 160.0


def test_mavsdk_mission_switches_adaptation_and_steps_the_roll(flight):
    # GIVEN a mission: adaptation on at 0.2 s, roll reference 5° at 1.5 s (mission time)
    items = [
        MissionItem(0, MAV_FRAME_MISSION, MAV_CMD_USER_3, 1, 1, 1.0, 0, 0, 0, 200_000, 0, 0, 0),
        MissionItem(1, MAV_FRAME_MISSION, MAV_CMD_USER_1, 0, 1, 5.0, 0, 0, 0, 1_500_000, 0, 0, 0),
    ]
    with mission_progress(flight.mission, 2) as (done, progress):
        flight.mission.upload_mission(items)
        # WHEN MAVSDK arms (flight and mission time start on the first armed tick) and starts
        # the mission (in this order: MAVSDK's arm() switches a PX4 in MISSION to HOLD first)
        flight.act.arm()
        wait_for(flight.tel.armed, 1.0, "armed in telemetry")
        flight.mission.start_mission()
        wait_for(lambda: locked(flight, mission_time_s) >= 1.2, 3.0, "1.2 s of flight")
        before = locked(flight, lambda f: f.true_euler_deg())  # hovering, before the step
        # THEN both items run (progress 2 of 2), the MRAC is on ...
        assert done.wait(5.0), (
            progress,
            locked(
                flight,
                lambda f: (
                    f.core.mode,
                    f.core.sequencer.current,
                    len(f.core.sequencer.items),
                    mission_time_s(f),
                    f.core.adaptive,
                ),
            ),
        )
    assert locked(flight, lambda f: f.core.adaptive)
    # ... and after a settling second the plant has rolled by the 5° step
    time.sleep(1.0)
    after = locked(flight, lambda f: f.true_euler_deg())
    d_roll, d_pitch = after[0] - before[0], after[1] - before[1]
    assert abs(d_roll - 5.0) < STEP_TOL_DEG and abs(d_pitch) < STEP_TOL_DEG, (before, after)
    reported = flight.tel.attitude_euler()
    assert abs(reported.roll_deg - 5.0) < EST_TOL_DEG, reported


def test_mavsdk_offboard_set_point_tilts_the_plant_then_hold(flight):
    # GIVEN an armed vehicle hovering
    flight.act.arm()
    wait_for(flight.tel.armed, 1.0, "armed in telemetry")
    # WHEN MAVSDK streams an attitude set point (level, pitch -6°, heading kept) and starts
    est = flight.tel.attitude_euler()
    before = locked(flight, lambda f: f.true_euler_deg())
    flight.offb.set_attitude(Attitude(0.0, -6.0, est.yaw_deg, 0.5))
    flight.offb.start()
    wait_for(lambda: flight.tel.flight_mode() == FlightMode.OFFBOARD, 1.0, "OFFBOARD")
    time.sleep(1.0)
    after = locked(flight, lambda f: f.true_euler_deg())
    # THEN the plant's true attitude turns by the commanded change from level ...
    d_roll = after[0] - before[0]
    d_pitch = after[1] - before[1]
    want_roll, want_pitch = 0.0 - est.roll_deg, -6.0 - est.pitch_deg
    assert abs(d_pitch - want_pitch) < STEP_TOL_DEG, (before, after, est)
    assert abs(d_roll - want_roll) < STEP_TOL_DEG, (before, after, est)
    # ... and the estimate MAVSDK reports holds the set point
    now = flight.tel.attitude_euler()
    assert abs(now.pitch_deg + 6.0) < EST_TOL_DEG and abs(now.roll_deg) < EST_TOL_DEG, now
    # AND stopping offboard leaves the vehicle in HOLD, still armed
    flight.offb.stop()
    wait_for(lambda: flight.tel.flight_mode() == FlightMode.HOLD, 1.0, "HOLD")
    assert locked(flight, lambda f: (f.core.mode, f.core.armed)) == (MODE_HOLD, True)

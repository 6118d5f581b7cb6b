"""Offboard: SET_ATTITUDE_TARGET forms, refusals, set-point loss, no ground-loss failsafe."""

from __future__ import annotations

import math

from ground_fakes import quat_from_euler
from ground_rig import acks, command_long
from pymavlink.dialects.v20 import common as mav

from controller.core.vehicle_api import MODE_HOLD, MODE_MISSION, MODE_OFFBOARD
from controller.law.events import AttitudeStep


def setpoint(mask: int, q=(1.0, 0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), thrust=0.5):
    return mav.MAVLink_set_attitude_target_message(0, 1, 1, mask, list(q), *rates, thrust)


def test_attitude_form_reaches_the_core_as_an_attitude_set_point(rig):
    # GIVEN MAVSDK's set_attitude(10, -5, 30, 0.6): type_mask 7, q the ZYX quaternion
    q = quat_from_euler(math.radians(10), math.radians(-5), math.radians(30))
    rig.exchange(setpoint(7, q, thrust=0.6))
    sp = rig.vehicle.setpoints[-1]
    # THEN the core gets that attitude (unit norm, float32 precision), no rates, thrust 0.6
    assert sp.omega_B_sp_rad_s is None
    assert all(math.isclose(a, b, abs_tol=1e-6) for a, b in zip(sp.q_NB_sp, q))
    assert math.isclose(math.fsum(c * c for c in sp.q_NB_sp), 1.0, abs_tol=1e-12)
    assert math.isclose(sp.thrust, 0.6, abs_tol=1e-7)


def test_rate_form_reaches_the_core_as_a_rate_set_point(rig):
    # GIVEN MAVSDK's set_attitude_rate: type_mask 128, q zeros, rates in rad/s
    rig.exchange(setpoint(128, (0.0, 0.0, 0.0, 0.0), (0.1, -0.2, math.radians(45)), 0.5))
    sp = rig.vehicle.setpoints[-1]
    # THEN the core gets the rates and no attitude
    assert sp.q_NB_sp is None
    assert all(
        math.isclose(a, b, abs_tol=1e-7)
        for a, b in zip(sp.omega_B_sp_rad_s, (0.1, -0.2, math.radians(45)))
    )


def test_rate_form_with_an_ignored_axis_is_refused(rig):
    # GIVEN a rate set point that ignores the yaw rate (type_mask 0x80 | 0x04)
    out = rig.exchange(setpoint(0x84, (0.0, 0.0, 0.0, 0.0), (0.1, 0.1, 0.0)))
    # THEN nothing reaches the core; it is counted and explained once
    assert rig.vehicle.setpoints == []
    assert rig.gl.counters.setpoints_rejected == 1
    assert any("three rates" in t for t in rig.gcs.statustexts(out))


def test_refused_set_points_are_explained_at_most_once_a_second(rig):
    # GIVEN a stream of bad set points (thrust 1.5) at 20 Hz for 1 s
    out = []
    for _ in range(20):
        out += rig.exchange(setpoint(7, thrust=1.5), seconds=0.05)
    # THEN all 20 are refused but only one STATUSTEXT is sent
    assert rig.gl.counters.setpoints_rejected == 20
    assert len([t for t in rig.gcs.statustexts(out) if "thrust" in t]) == 1


def test_a_quaternion_far_from_unit_norm_is_refused(rig):
    # GIVEN an attitude set point with q of norm 0.5
    rig.exchange(setpoint(7, (0.5, 0.0, 0.0, 0.0)))
    # THEN it does not reach the core
    assert rig.vehicle.setpoints == [] and rig.gl.counters.setpoints_rejected == 1


def test_set_point_loss_in_offboard_switches_to_hold_after_the_timeout(rig_factory):
    # GIVEN OFFBOARD entered with set points streaming, loss timeout 0.5 s
    rig = rig_factory(offboard_timeout_s=0.5)
    for _ in range(4):
        rig.exchange(setpoint(7), seconds=0.05)
    assert acks(rig.exchange(command_long(176, 1.0, 6.0, 0.0)), 176) == [0]
    # WHEN the stream stops after one more set point (received at the next service call)
    rig.exchange(setpoint(7), seconds=0.001)
    t_last = rig.now_s
    while rig.vehicle.mode == MODE_OFFBOARD and rig.now_s - t_last < 2.0:
        out = rig.run(0.001)
    # THEN HOLD comes 0.5 s (+ one 20 ms state poll) after the last set point, with a warning
    assert rig.vehicle.mode == MODE_HOLD
    assert 0.5 <= rig.now_s - t_last <= 0.53
    assert any("HOLD" in t for t in rig.gcs.statustexts(out))
    assert rig.gl.counters.offboard_losses == 1


def test_ground_silence_does_not_stop_a_mission(rig):
    # GIVEN an armed vehicle flying a mission
    rig.vehicle.events = [AttitudeStep(60_000_000, 0.0, 0.0, 0.0)]
    rig.exchange(command_long(400, 1.0))
    rig.exchange(command_long(176, 1.0, 4.0, 4.0))
    calls_before = list(rig.vehicle.calls)
    # WHEN the ground stations say nothing for 20 s
    rig.run(20.0, dt_s=0.002)
    # THEN the ground link asks nothing of the core: still armed, still in MISSION
    assert rig.vehicle.calls == calls_before
    assert rig.vehicle.armed and rig.vehicle.mode == MODE_MISSION

"""PX4's ground-station streams: position, GPS, battery, outputs, estimator, home on arming.

Rates are judged on the rig's virtual clock (``service(now_s)``), so the test holds on a
loaded machine.
"""

from __future__ import annotations

import math

import pytest
from ground_rig import command_long
from pymavlink.dialects.v20 import common as mav

from controller.core.vehicle_api import BatteryReading
from controller.vehicle.ground_link_telemetry import DEFAULT_HOME
from hil_bridge.records import GpsFrame
from plant.model.gps import project
from plant.model.setup import PlantSetup
from plant.physics.simulator import Simulator

# PX4 mavlink_main.cpp streams_mode_normal (the UDP GCS link), in Hz
PX4_NORMAL_HZ = {
    "GLOBAL_POSITION_INT": 5.0, "GPS_RAW_INT": 5.0, "VFR_HUD": 4.0,
    "LOCAL_POSITION_NED": 1.0, "ALTITUDE": 1.0, "SERVO_OUTPUT_RAW": 1.0,
    "HOME_POSITION": 0.5, "BATTERY_STATUS": 0.5, "ESTIMATOR_STATUS": 0.5,
}


def _fix(north_m: float = 0.0, east_m: float = 0.0, t_us: int = 1_000_000) -> GpsFrame:
    from plant.model.gps import reproject

    lat, lon = reproject(north_m, east_m, DEFAULT_HOME.lat_deg, DEFAULT_HOME.lon_deg)
    return GpsFrame(t_us, lat, lon, DEFAULT_HOME.alt_m + 1.5, (0.3, -0.4, 0.0), 0.5, 306.9,
                    0.5, 0.8, 3, 12, 0, None)


def _with_sensors(rig) -> None:
    rig.vehicle.gps = _fix(3.0, -4.0)
    rig.vehicle.battery = BatteryReading(12.1, 14.5, 20.0, 0.97, 0)


def test_every_stream_runs_at_px4s_default_rate_over_10_s(rig):
    # GIVEN a vehicle with a GPS fix and a battery reading
    _with_sensors(rig)
    # WHEN 10 s of the (virtual) wall clock pass
    msgs = rig.run(10.0)
    # THEN each PX4 stream arrives at PX4's default rate of a GCS link, within 20 %
    for name, hz in PX4_NORMAL_HZ.items():
        n = len(rig.gcs.of_type(name, msgs))
        assert abs(n - 10.0 * hz) <= 0.2 * 10.0 * hz, (name, n, hz)


def test_position_streams_carry_the_gps_fix_and_the_estimated_height(rig):
    # GIVEN a fix 3 m north, 4 m west of the origin and an estimated height of 2.5 m
    _with_sensors(rig)
    rig.vehicle.height_m = 2.5
    msgs = rig.run(2.0)
    # THEN LOCAL_POSITION_NED has x, y from the fix and z = -height
    lp = rig.gcs.of_type("LOCAL_POSITION_NED", msgs)[-1]
    assert (lp.x, lp.y, lp.z) == pytest.approx((3.0, -4.0, -2.5), abs=1e-3)
    assert (lp.vx, lp.vy) == pytest.approx((0.3, -0.4))
    # AND GLOBAL_POSITION_INT has the fix's lat/lon and the altitude origin + height
    gp = rig.gcs.of_type("GLOBAL_POSITION_INT", msgs)[-1]
    assert gp.lat == round(rig.vehicle.gps.lat_deg * 1e7)
    assert gp.alt == round((DEFAULT_HOME.alt_m + 2.5) * 1000)
    assert gp.relative_alt == 2500  # home at the origin until armed
    # AND ALTITUDE and VFR_HUD agree
    alt = rig.gcs.of_type("ALTITUDE", msgs)[-1]
    assert alt.altitude_local == pytest.approx(2.5)
    hud = rig.gcs.of_type("VFR_HUD", msgs)[-1]
    assert hud.alt == pytest.approx(DEFAULT_HOME.alt_m + 2.5)
    assert hud.groundspeed == pytest.approx(0.5)


def test_no_position_is_sent_before_the_first_fix(rig):
    # GIVEN a vehicle without GPS fix
    msgs = rig.run(2.0)
    # THEN no GLOBAL_POSITION_INT, LOCAL_POSITION_NED nor GPS_RAW_INT (nothing rather than zeros)
    for name in ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "GPS_RAW_INT", "BATTERY_STATUS"):
        assert rig.gcs.of_type(name, msgs) == []
    # AND SYS_STATUS says the battery is not measured
    ss = rig.gcs.of_type("SYS_STATUS", msgs)[-1]
    assert (ss.voltage_battery, ss.current_battery, ss.battery_remaining) == (65535, -1, -1)


def test_battery_fields_in_battery_status_and_sys_status(rig):
    _with_sensors(rig)
    msgs = rig.run(2.5)
    bs = rig.gcs.of_type("BATTERY_STATUS", msgs)[-1]
    assert (bs.voltages[0], bs.current_battery, bs.current_consumed, bs.battery_remaining) == (
        12100, 1450, 20, 97)
    ss = rig.gcs.of_type("SYS_STATUS", msgs)[-1]
    assert (ss.voltage_battery, ss.current_battery, ss.battery_remaining) == (12100, 1450, 97)
    assert ss.onboard_control_sensors_present & mav.MAV_SYS_STATUS_SENSOR_BATTERY
    assert ss.onboard_control_sensors_present & mav.MAV_SYS_STATUS_SENSOR_GPS


def test_home_is_reset_on_arming_and_sent_at_once(rig):
    # GIVEN a vehicle 3 m north, 4 m west of the origin, 2.5 m up
    _with_sensors(rig)
    rig.vehicle.height_m = 2.5
    rig.run(0.1)
    # WHEN a ground station arms it
    out = rig.exchange(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), seconds=0.03)
    # THEN HOME_POSITION comes within the same few ms, at the vehicle's position
    hp = rig.gcs.of_type("HOME_POSITION", out)
    assert hp, "no HOME_POSITION on arming"
    assert (hp[-1].x, hp[-1].y, hp[-1].z) == pytest.approx((3.0, -4.0, -2.5), abs=1e-3)
    assert hp[-1].latitude == round(rig.vehicle.gps.lat_deg * 1e7)
    # AND the relative altitude is now measured from there
    gp = rig.gcs.of_type("GLOBAL_POSITION_INT", rig.run(0.5))[-1]
    assert gp.relative_alt == 0
    # AND the arming is announced as PX4 announces it
    assert "Armed by external command" in rig.gcs.statustexts(out)
    infos = [m for m in rig.gcs.of_type("STATUSTEXT", out) if m.severity == mav.MAV_SEVERITY_INFO]
    assert infos


def test_servo_output_raw_is_the_esc_commands_as_pwm(rig):
    rig.exchange(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    so = rig.gcs.of_type("SERVO_OUTPUT_RAW", rig.run(1.5))[-1]
    assert (so.servo1_raw, so.servo2_raw, so.servo3_raw, so.servo4_raw) == (1500,) * 4
    assert so.servo5_raw == 0


def test_estimator_status_flags_say_what_is_estimated(rig):
    msgs = rig.run(2.5)
    flags = rig.gcs.of_type("ESTIMATOR_STATUS", msgs)[-1].flags
    assert flags & mav.ESTIMATOR_ATTITUDE and flags & mav.ESTIMATOR_POS_VERT_ABS
    assert not flags & mav.ESTIMATOR_POS_HORIZ_ABS  # no fix, no horizontal position
    _with_sensors(rig)
    flags = rig.gcs.of_type("ESTIMATOR_STATUS", rig.run(2.5))[-1].flags
    assert flags & mav.ESTIMATOR_POS_HORIZ_ABS


def test_gps_position_is_within_its_noise_of_the_plants_truth(rig):
    # GIVEN the plant's GPS fixes of a vehicle held at its start (1.5 m, origin), σ_h known
    sim = Simulator(PlantSetup())
    try:
        sigma = sim.gps.eph_m  # the fix's σ_h: the receiver's bias and its noise (plant.model.gps)
        errors = []
        for _ in range(2000):  # 2 s at 1 kHz: 20 fixes at 10 Hz
            sim.advance_held()
            _sensor, fix, _truth = sim.frames()
            if fix is None:
                continue
            # WHEN the vehicle reports that fix on the ground link
            rig.vehicle.gps = fix
            gp = rig.gcs.of_type("GLOBAL_POSITION_INT", rig.run(0.25))[-1]
            n, e = project(gp.lat * 1e-7, gp.lon * 1e-7, DEFAULT_HOME.lat_deg,
                           DEFAULT_HOME.lon_deg)
            truth = sim.state.p_N_m
            errors.append(math.hypot(n - truth[0], e - truth[1]))
    finally:
        sim.close()
    # THEN each reported position is within 4 σ (+ the 1e-7 deg resolution) of the truth
    assert len(errors) >= 15
    assert max(errors) <= 4.0 * math.sqrt(2.0) * sigma + 0.02, (max(errors), sigma)



def test_get_home_position_is_answered_not_unsupported(rig):
    # GIVEN MAVProxy's request every 2 s: MAV_CMD_GET_HOME_POSITION (410)
    out = rig.exchange(command_long(mav.MAV_CMD_GET_HOME_POSITION))
    # THEN it is ACCEPTED and HOME_POSITION follows at once
    from ground_rig import acks

    assert acks(out, mav.MAV_CMD_GET_HOME_POSITION) == [mav.MAV_RESULT_ACCEPTED]
    assert rig.gcs.of_type("HOME_POSITION", out)


def test_autopilot_version_claims_ftp_and_nothing_unserved():
    from controller.vehicle.ground_link_telemetry import CAPABILITIES

    assert CAPABILITIES & mav.MAV_PROTOCOL_CAPABILITY_FTP
    for absent in (mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
                   mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
                   mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
                   mav.MAV_PROTOCOL_CAPABILITY_TERRAIN,
                   mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST):
        assert not CAPABILITIES & absent

"""Ground telemetry of the vehicle: HEARTBEAT, SYS_STATUS, attitude streams, estimates, rates.

All tests run a GroundLink with the fake core over loopback UDP on a virtual clock.
"""

from __future__ import annotations

import math
import struct

from ground_fakes import FakeVehicle, quat_from_euler
from ground_rig import acks, command_long
from pymavlink.dialects.v20 import common as mav

from controller.core.vehicle_api import MODE_HOLD, MODE_STABILIZED
from controller.vehicle.ground_link_telemetry import ESTIMATE_NAMES, euler_zyx

F32 = 1e-6  # float32 round trip of values of order 1


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def test_heartbeat_identifies_a_px4_quadrotor_in_stabilized(rig):
    # GIVEN a disarmed vehicle in STABILIZED
    # WHEN its heartbeats are read
    hb = rig.gcs.of_type("HEARTBEAT", rig.run(1.0))[-1]
    # THEN they say quadrotor, PX4, custom mode enabled without the armed bit, PX4 layout
    assert (hb.type, hb.autopilot) == (mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4)
    assert hb.base_mode == mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.custom_mode == 7 << 16 == MODE_STABILIZED.custom_mode
    assert hb.system_status == mav.MAV_STATE_STANDBY


def test_heartbeat_rate_follows_heartbeat_hz(rig_factory):
    # GIVEN a ground link with heartbeat_hz = 5
    rig = rig_factory(heartbeat_hz=5.0)
    # WHEN 10 s of wall time pass
    n = len(rig.gcs.of_type("HEARTBEAT", rig.run(10.0)))
    # THEN 50 heartbeats arrive (one period of phase either way)
    assert 49 <= n <= 51


def test_arming_sends_an_extra_heartbeat_right_after_the_ack(rig):
    # GIVEN a disarmed vehicle, heartbeats at 2 Hz
    rig.run(0.1)
    # WHEN an ARM command is handled (one service call)
    rig.gcs.send(command_long(400, 1.0))
    rig.now_s += 1e-3
    rig.gl.service(rig.now_s)
    out = rig.gcs.poll()
    kinds = [m.get_type() for m in out]
    # THEN the ACK is followed, in the same call, by a HEARTBEAT with the armed bit
    assert "COMMAND_ACK" in kinds
    after = out[kinds.index("COMMAND_ACK") + 1 :]
    hbs = [m for m in after if m.get_type() == "HEARTBEAT"]
    assert hbs and hbs[0].base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hbs[0].system_status == mav.MAV_STATE_ACTIVE


def test_a_mode_change_by_the_core_is_announced_within_a_state_poll(rig):
    # GIVEN a vehicle in STABILIZED, state polled at 50 Hz, heartbeats at 2 Hz
    rig.run(0.3)
    # WHEN the core switches to HOLD on its own
    rig.vehicle.mode = MODE_HOLD
    out = rig.run(0.025)
    # THEN a HEARTBEAT with HOLD's custom mode arrives within 25 ms (not 500 ms)
    hbs = rig.gcs.of_type("HEARTBEAT", out)
    assert hbs and hbs[-1].custom_mode == MODE_HOLD.custom_mode == 0x03040000


def test_attitude_carries_the_zyx_euler_angles_of_the_estimate(rig):
    # GIVEN an estimate at roll 10°, pitch -5°, yaw 30° turning at (0.1, -0.2, 0.3) rad/s
    angles = (math.radians(10.0), math.radians(-5.0), math.radians(30.0))
    rig.vehicle.q = quat_from_euler(*angles)
    rig.vehicle.step = lambda dt: None  # hold the state still
    rig.vehicle.omega = (0.1, -0.2, 0.3)
    # WHEN ATTITUDE is read
    att = rig.gcs.of_type("ATTITUDE", rig.run(0.1))[-1]
    # THEN it carries those angles and rates (float32 precision)
    assert math.isclose(att.roll, angles[0], abs_tol=F32)
    assert math.isclose(att.pitch, angles[1], abs_tol=F32)
    assert math.isclose(att.yaw, angles[2], abs_tol=F32)
    assert (att.rollspeed, att.pitchspeed, att.yawspeed) == tuple(map(f32, (0.1, -0.2, 0.3)))


def test_euler_zyx_inverts_the_zyx_quaternion_near_gimbal_lock():
    # GIVEN quaternions built from ZYX angles including pitch 89.9°
    for angles in ((0.3, -0.2, 2.5), (-1.0, 1.5690, 0.1), (0.0, 0.0, -3.1)):
        # WHEN converted back
        back = euler_zyx(quat_from_euler(*angles))
        # THEN the angles come back (to 1e-6 rad away from the singularity)
        tol = 1e-3 if abs(angles[1]) > 1.5 else 1e-9
        assert all(math.isclose(a, b, abs_tol=tol) for a, b in zip(angles, back))


def test_attitude_quaternion_is_the_estimate_itself(rig):
    # GIVEN an estimate q
    q = quat_from_euler(0.2, 0.1, -0.4)
    rig.vehicle.q = q
    rig.vehicle.step = lambda dt: None
    # WHEN ATTITUDE_QUATERNION is read
    aq = rig.gcs.of_type("ATTITUDE_QUATERNION", rig.run(0.1))[-1]
    # THEN q1..q4 are (w, x, y, z) of the estimate; no representation offset
    assert (aq.q1, aq.q2, aq.q3, aq.q4) == tuple(map(f32, q))
    assert list(aq.repr_offset_q) == [0.0, 0.0, 0.0, 0.0]


def test_attitude_streams_run_at_50_hz_by_default(rig):
    # GIVEN the default rates
    # WHEN 2 s pass
    out = rig.run(2.0)
    # THEN about 100 of each 50 Hz stream arrive
    for kind in ("ATTITUDE", "ATTITUDE_QUATERNION", "ATTITUDE_TARGET", "HIGHRES_IMU"):
        assert 99 <= len(rig.gcs.of_type(kind, out)) <= 101, kind


def test_attitude_target_carries_the_command_and_collective(rig):
    # GIVEN a commanded attitude q_c and collective 0.6 (an offboard set point in the fake)
    q_c = quat_from_euler(0.0, 0.3, 0.0)
    rig.vehicle.setpoint = type("Sp", (), {"q_NB_sp": q_c, "thrust": 0.6})()
    rig.vehicle.step = lambda dt: None
    # WHEN ATTITUDE_TARGET is read
    at = rig.gcs.of_type("ATTITUDE_TARGET", rig.run(0.1))[-1]
    # THEN q is q_c, thrust 0.6, body rates flagged valid (type_mask 0)
    assert tuple(at.q) == tuple(map(f32, q_c))
    assert at.thrust == f32(0.6) and at.type_mask == 0


def test_no_attitude_is_sent_before_sensor_data(rig_factory):
    # GIVEN a vehicle that has no sensor data yet
    rig = rig_factory(vehicle=FakeVehicle(sensors=False))
    # WHEN 1 s passes
    out = rig.run(1.0)
    kinds = {m.get_type() for m in out}
    # THEN heartbeats flow but no attitude / IMU messages (no zeros stand in for data)
    assert "HEARTBEAT" in kinds
    assert not kinds & {"ATTITUDE", "ATTITUDE_QUATERNION", "ATTITUDE_TARGET", "HIGHRES_IMU"}


def test_sys_status_shows_no_sensor_before_sensor_data(rig_factory):
    # GIVEN a vehicle without sensor data
    rig = rig_factory(vehicle=FakeVehicle(sensors=False))
    st = rig.gcs.of_type("SYS_STATUS", rig.run(1.0))[-1]
    # THEN gyro, accel, mag and baro are not present
    sensors = (
        mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
        | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
        | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    )
    assert st.onboard_control_sensors_present & sensors == 0
    assert st.onboard_control_sensors_health & sensors == 0


def test_sys_status_shows_sensors_present_enabled_healthy_with_data(rig):
    # GIVEN a vehicle with gyro, accel, mag and baro data and the HIL link up
    st = rig.gcs.of_type("SYS_STATUS", rig.run(1.0))[-1]
    sensors = (
        mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
        | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
        | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    )
    # THEN the four are present, enabled and healthy; battery reported unknown
    for field in ("present", "enabled", "health"):
        assert getattr(st, f"onboard_control_sensors_{field}") & sensors == sensors, field
    assert (st.voltage_battery, st.current_battery, st.battery_remaining) == (65535, -1, -1)


def test_extended_sys_state_reports_landed_then_in_air(rig):
    # GIVEN a landed (disarmed) vehicle
    landed = rig.gcs.of_type("EXTENDED_SYS_STATE", rig.run(1.1))[-1].landed_state
    # WHEN it arms (the fake is in the air once armed)
    rig.exchange(command_long(400, 1.0))
    in_air = rig.gcs.of_type("EXTENDED_SYS_STATE", rig.run(1.1))[-1].landed_state
    # THEN the landed state goes ON_GROUND -> IN_AIR
    assert (landed, in_air) == (mav.MAV_LANDED_STATE_ON_GROUND, mav.MAV_LANDED_STATE_IN_AIR)


def test_named_values_carry_the_adaptive_estimates(rig):
    # GIVEN Θ̂ = (0.1, 0.2, 0.3), Λ̂ = (1.0, 1.1, 1.2), τ̂_d = (-0.01, 0.02, -0.03) in the core
    out = rig.run(0.2)
    got = {m.name: m.value for m in rig.gcs.of_type("NAMED_VALUE_FLOAT", out)}
    want = dict(zip(ESTIMATE_NAMES, (0.1, 0.2, 0.3, 1.0, 1.1, 1.2, -0.01, 0.02, -0.03)))
    # THEN each estimate arrives under its name (<= 10 characters) with its value
    assert all(len(n) <= 10 for n in want)
    assert got == {n: f32(v) for n, v in want.items()}
    assert rig.gcs.of_type("NAMED_VALUE_INT")[-1].name == "adaptive"


def test_highres_imu_carries_the_last_sample_and_flags_it(rig):
    # GIVEN an IMU sample at rest: accel (0, 0, -9.81), mag (0.21, 0, 0.43), 1013.25 hPa
    imu = rig.gcs.of_type("HIGHRES_IMU", rig.run(0.1))[-1]
    # THEN the values and the accel|gyro|mag|abs_pressure|pressure_alt|temperature bits
    assert (imu.xacc, imu.yacc, imu.zacc) == (0.0, 0.0, f32(-9.81))
    assert (imu.xmag, imu.zmag, imu.abs_pressure) == (f32(0.21), f32(0.43), f32(1013.25))
    assert imu.fields_updated == 0b1101111111111 & ~(1 << 10)
    assert math.isnan(imu.diff_pressure)


def test_set_message_interval_changes_a_stream_rate(rig):
    # GIVEN ATTITUDE at 50 Hz
    # WHEN a ground station sets its interval to 100 ms
    assert acks(rig.exchange(command_long(511, 30.0, 100000.0)), 511) == [0]
    n = len(rig.gcs.of_type("ATTITUDE", rig.run(2.0)))
    # THEN it runs at 10 Hz
    assert 19 <= n <= 21


def test_set_message_interval_minus_one_stops_and_zero_restores(rig):
    # GIVEN ATTITUDE streaming
    # WHEN it is disabled (-1), then restored to its default (0)
    rig.exchange(command_long(511, 30.0, -1.0))
    off = len(rig.gcs.of_type("ATTITUDE", rig.run(1.0)))
    rig.exchange(command_long(511, 30.0, 0.0))
    back = len(rig.gcs.of_type("ATTITUDE", rig.run(1.0)))
    # THEN none arrive while disabled and 50 Hz again after the reset
    assert off == 0 and 49 <= back <= 51


def test_set_message_interval_refuses_unknown_streams_and_too_fast_rates(rig):
    # GIVEN a ground link
    # WHEN asked for a message it does not stream (STATUSTEXT 253), or ATTITUDE every 100 µs
    a = acks(rig.exchange(command_long(511, 253.0, 100000.0)), 511)
    b = acks(rig.exchange(command_long(511, 30.0, 100.0)), 511)
    # THEN both are DENIED and ATTITUDE keeps its rate
    assert a == b == [mav.MAV_RESULT_DENIED]
    assert 49 <= len(rig.gcs.of_type("ATTITUDE", rig.run(1.0))) <= 51


def test_get_message_interval_reports_the_current_interval(rig):
    # GIVEN ATTITUDE at its default 50 Hz
    out = rig.exchange(command_long(510, 30.0))
    # THEN MESSAGE_INTERVAL says 20000 µs
    mi = rig.gcs.of_type("MESSAGE_INTERVAL", out)
    assert acks(out, 510) == [0] and (mi[0].message_id, mi[0].interval_us) == (30, 20000)


def test_request_message_autopilot_version_advertises_bytewise_params(rig):
    # GIVEN MAVSDK's first request after discovery
    out = rig.exchange(command_long(512, 148.0))
    # THEN it is ACCEPTED and AUTOPILOT_VERSION follows with MAVLink 2, MISSION_INT,
    # byte-wise parameter encoding and SET_ATTITUDE_TARGET
    assert acks(out, 512) == [0]
    av = rig.gcs.of_type("AUTOPILOT_VERSION", out)
    assert len(av) == 1
    caps = (
        mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    )
    assert av[0].capabilities & caps == caps
    assert not av[0].capabilities & mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST


def test_request_message_home_position_gives_the_configured_home(rig_factory):
    # GIVEN a ground link whose home is 47.5 N, 8.25 E, 400.5 m
    from controller.vehicle.ground_link_telemetry import Home

    rig = rig_factory(home=Home(47.5, 8.25, 400.5))
    out = rig.exchange(command_long(512, 242.0))
    hp = rig.gcs.of_type("HOME_POSITION", out)
    # THEN HOME_POSITION carries it in degE7 / mm at the local origin
    assert (hp[0].latitude, hp[0].longitude, hp[0].altitude) == (475000000, 82500000, 400500)
    assert (hp[0].x, hp[0].y, hp[0].z) == (0.0, 0.0, 0.0)


def test_telemetry_reaches_every_ground_link(rig):
    # GIVEN two links (API and GCS ports)
    rig.run(1.0)
    # THEN both receive heartbeats and attitude
    for gcs in (rig.gcs, rig.gcs2):
        assert gcs.of_type("HEARTBEAT") and gcs.of_type("ATTITUDE")


def test_short_status_text_is_one_unchunked_frame(rig):
    # GIVEN a short text
    rig.gl.status_text(mav.MAV_SEVERITY_INFO, "adaptation on")
    st = rig.gcs.of_type("STATUSTEXT", rig.gcs.poll())
    # THEN one STATUSTEXT with id 0 (not chunked)
    assert [(s.severity, s.text, s.id) for s in st] == [(6, "adaptation on", 0)]


def test_long_status_text_is_chunked_and_reassembles(rig):
    # GIVEN a 120-character text
    text = "".join(chr(ord("a") + i % 26) for i in range(120))
    rig.gl.status_text(mav.MAV_SEVERITY_WARNING, text)
    st = rig.gcs.of_type("STATUSTEXT", rig.gcs.poll())
    # THEN three chunks with one non-zero id and chunk_seq 0, 1, 2 reassemble to the text
    assert [s.chunk_seq for s in st] == [0, 1, 2]
    assert len({s.id for s in st}) == 1 and st[0].id != 0
    assert "".join(s.text for s in st) == text


def test_status_text_refuses_a_bad_severity(rig):
    # GIVEN a severity outside MAV_SEVERITY 0..7
    # THEN status_text raises naming it
    import pytest

    with pytest.raises(ValueError, match="severity 9"):
        rig.gl.status_text(9, "x")


def test_streams_are_staggered_so_no_call_sends_a_burst(rig):
    # GIVEN the default streams (four at 50 Hz, nine estimates at 10 Hz, ...)
    rig.run(0.5)
    # WHEN 2 s of 1 kHz service calls run, including a 0.3 s stall of the loop
    per_call = []
    for k in range(2000):
        rig.now_s += 0.3 if k == 1000 else 1e-3
        rig.gl.service(rig.now_s)
        per_call.append(len(rig.gcs.poll()))
    # THEN no call sends more than 2 messages (on this link), before or after the stall
    assert max(per_call) <= 2, sorted(per_call)[-5:]


def test_messages_with_an_id_field_arrive_as_themselves(rig):
    # GIVEN traffic of STATUSTEXT and HIGHRES_IMU (both have a field named "id")
    rig.gl.status_text(mav.MAV_SEVERITY_INFO, "x" * 120)  # chunked: id != 0
    out = rig.run(0.5)
    # THEN they arrive under their own message ids and every HEARTBEAT is the vehicle's own
    assert rig.gcs.of_type("HIGHRES_IMU", out) and len(rig.gcs.of_type("STATUSTEXT")) == 3
    assert {(h.type, h.autopilot) for h in rig.gcs.of_type("HEARTBEAT")} == {
        (mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4)
    }

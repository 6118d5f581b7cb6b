"""COMMAND_LONG / COMMAND_INT: ACK to the sender, execution on the core, de-duplication."""

from __future__ import annotations

import math

from ground_fakes import FakeVehicle
from ground_rig import GCS_COMPID, GCS_SYSID, acks, command_long
from pymavlink.dialects.v20 import common as mav

from controller.core.vehicle_api import MODE_HOLD, MODE_MISSION, MODE_OFFBOARD, FlightMode
from controller.law.events import AttitudeStep

NAN = math.nan
ACCEPTED, DENIED, UNSUPPORTED = (
    mav.MAV_RESULT_ACCEPTED,
    mav.MAV_RESULT_DENIED,
    mav.MAV_RESULT_UNSUPPORTED,
)


def test_arm_is_executed_and_acked_to_its_sender(rig):
    # GIVEN a disarmed vehicle
    # WHEN MAVSDK's arm command arrives (p1 = 1, the rest NaN)
    out = rig.exchange(command_long(400, 1.0))
    ack = rig.gcs.of_type("COMMAND_ACK", out)
    # THEN the core armed once and the ACK (ACCEPTED) is addressed to 245/190
    assert rig.vehicle.count("arm") == 1 and rig.vehicle.armed
    assert [(a.command, a.result, a.target_system, a.target_component) for a in ack] == [
        (400, ACCEPTED, GCS_SYSID, GCS_COMPID)
    ]


def test_disarm_is_executed(rig):
    # GIVEN an armed vehicle
    rig.exchange(command_long(400, 1.0))
    # WHEN disarm (p1 = 0) arrives
    result = acks(rig.exchange(command_long(400, 0.0)), 400)
    # THEN it is ACCEPTED and the core disarmed
    assert result == [ACCEPTED] and not rig.vehicle.armed


def test_a_refused_arm_is_denied_with_the_reason_in_a_statustext(rig):
    # GIVEN a core that refuses to arm
    rig.vehicle.refuse["arm"] = "HIL link down"
    # WHEN arm arrives
    out = rig.exchange(command_long(400, 1.0))
    # THEN the ACK is DENIED and a STATUSTEXT carries the core's reason
    assert acks(out, 400) == [DENIED]
    assert any("HIL link down" in t for t in rig.gcs.statustexts(out))


def test_an_unknown_command_is_unsupported(rig):
    # GIVEN a command the vehicle does not implement (NAV_TAKEOFF 22)
    out = rig.exchange(command_long(22, 0.0))
    # THEN it is acked UNSUPPORTED (so MAVSDK does not retry) and counted
    assert acks(out, 22) == [UNSUPPORTED]
    assert rig.gl.counters.commands_unsupported == 1


def test_arm_with_nan_param1_is_denied_without_calling_the_core(rig):
    # GIVEN an ARM_DISARM whose param1 is NaN
    out = rig.exchange(command_long(400, NAN))
    # THEN DENIED, the core untouched
    assert acks(out, 400) == [DENIED] and rig.vehicle.count("arm") == 0


def test_retransmitted_copies_are_reacked_and_executed_once(rig):
    # GIVEN an arm command that MAVSDK sends 4 times, 0.5 s apart (identical copies)
    results = []
    for _ in range(4):
        results += acks(rig.exchange(command_long(400, 1.0), seconds=0.5), 400)
    # THEN every copy is ACKed with the first result, the core armed once
    assert results == [ACCEPTED] * 4
    assert rig.vehicle.count("arm") == 1
    assert rig.gl.counters.commands_duplicate == 3


def test_retransmission_of_a_refused_command_repeats_the_refusal_without_executing(rig):
    # GIVEN a core that refuses to arm, and an arm command sent twice
    rig.vehicle.refuse["arm"] = "not ready"
    first = acks(rig.exchange(command_long(400, 1.0)), 400)
    del rig.vehicle.refuse["arm"]  # ready now: a second execution would succeed
    second = acks(rig.exchange(command_long(400, 1.0)), 400)
    # THEN the copy gets the first result (DENIED) and the core was asked once
    assert first == second == [DENIED]
    assert rig.vehicle.count("arm") == 1


def test_arm_disarm_arm_in_quick_succession_are_all_executed(rig):
    # GIVEN arm, disarm, arm within 0.1 s (same command id, different parameters)
    for p1 in (1.0, 0.0, 1.0):
        rig.exchange(command_long(400, p1), seconds=0.03)
    # THEN the core saw all three: a new parameter set is a new command
    assert (rig.vehicle.count("arm"), rig.vehicle.count("disarm")) == (2, 1)
    assert rig.vehicle.armed


def test_an_identical_command_after_the_dedupe_window_is_executed_again(rig_factory):
    # GIVEN a dedupe window of 2.5 s
    rig = rig_factory(command_dedupe_s=2.5)
    rig.exchange(command_long(400, 1.0))
    rig.run(3.0)
    # WHEN the same arm command arrives 3 s later
    rig.exchange(command_long(400, 1.0))
    # THEN it is executed again
    assert rig.vehicle.count("arm") == 2


def test_do_set_mode_is_decoded_from_param2_and_param3_only(rig):
    # GIVEN MAVSDK's HOLD request with p1 = 1 (thinks disarmed) and then p1 = 129 (armed)
    out1 = rig.exchange(command_long(176, 1.0, 4.0, 3.0))
    rig.vehicle.mode = FlightMode(7)
    out2 = rig.exchange(command_long(176, 129.0, 4.0, 3.0))
    # THEN both set HOLD = AUTO(4).LOITER(3)
    assert acks(out1, 176) == acks(out2, 176) == [ACCEPTED]
    assert [a for n, a in rig.vehicle.calls if n == "set_mode"] == [MODE_HOLD, MODE_HOLD]


def test_do_set_mode_with_an_invalid_main_mode_is_denied(rig):
    # GIVEN DO_SET_MODE with main mode 9 (not a PX4 main mode) and with NaN
    a = acks(rig.exchange(command_long(176, 1.0, 9.0, 0.0)), 176)
    b = acks(rig.exchange(command_long(176, 1.0, NAN, 0.0)), 176)
    # THEN both DENIED, the core untouched
    assert a == b == [DENIED] and rig.vehicle.count("set_mode") == 0


def test_offboard_is_denied_without_a_recent_set_point(rig):
    # GIVEN no SET_ATTITUDE_TARGET received
    out = rig.exchange(command_long(176, 1.0, 6.0, 0.0))
    # THEN OFFBOARD is DENIED with a STATUSTEXT and the core untouched
    assert acks(out, 176) == [DENIED] and rig.vehicle.count("set_mode") == 0
    assert any("OFFBOARD" in t for t in rig.gcs.statustexts(out))


def test_offboard_is_accepted_while_set_points_stream(rig):
    # GIVEN set points streaming at 20 Hz
    sp = mav.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1.0, 0, 0, 0], 0, 0, 0, 0.5)
    for _ in range(3):
        rig.exchange(sp, seconds=0.05)
    # WHEN OFFBOARD is asked for
    out = rig.exchange(command_long(176, 1.0, 6.0, 0.0))
    # THEN ACCEPTED and the vehicle is in OFFBOARD
    assert acks(out, 176) == [ACCEPTED] and rig.vehicle.mode == MODE_OFFBOARD


def test_adaptation_command_switches_the_mrac(rig):
    # GIVEN MAV_CMD_USER_3 (the mission's adaptation event as a command) with p1 = 1, then 0.5
    on = acks(rig.exchange(command_long(31012, 1.0)), 31012)
    bad = acks(rig.exchange(command_long(31012, 0.5)), 31012)
    # THEN on is ACCEPTED (adaptation enabled); 0.5 is DENIED
    assert on == [ACCEPTED] and bad == [DENIED]
    assert [a for n, a in rig.vehicle.calls if n == "set_adaptation"] == [True]


def test_mission_start_without_a_mission_is_denied(rig):
    # GIVEN no mission loaded
    out = rig.exchange(command_long(300, 0.0, 0.0))
    # THEN MISSION_START is DENIED
    assert acks(out, 300) == [DENIED] and rig.vehicle.mode != MODE_MISSION


def test_mission_start_from_an_item_sets_current_and_mission_mode(rig):
    # GIVEN a loaded mission of three items
    rig.vehicle.events = [AttitudeStep(i * 1000, 0.0, 0.0, 0.0) for i in range(3)]
    # WHEN MISSION_START with first item 1 arrives
    out = rig.exchange(command_long(300, 1.0, 0.0))
    # THEN current is 1 and the vehicle is in MISSION mode
    assert acks(out, 300) == [ACCEPTED]
    assert rig.vehicle.mission_current == 1 and rig.vehicle.mode == MODE_MISSION


def test_command_int_is_handled_like_command_long(rig):
    # GIVEN an arm as COMMAND_INT
    msg = mav.MAVLink_command_int_message(1, 1, 0, 400, 0, 0, 1.0, NAN, NAN, NAN, 0, 0, NAN)
    out = rig.exchange(msg)
    # THEN it is ACKed ACCEPTED and executed
    assert acks(out, 400) == [ACCEPTED] and rig.vehicle.armed


def test_a_command_for_another_system_is_ignored(rig):
    # GIVEN an arm addressed to system 2
    out = rig.exchange(command_long(400, 1.0, target=(2, 1)))
    # THEN no ACK, nothing executed, counted as not for us
    assert acks(out, 400) == [] and rig.vehicle.count("arm") == 0
    assert rig.gl.counters.not_for_us == 1


def test_request_autopilot_capabilities_sends_autopilot_version(rig):
    # GIVEN MAVSDK's fallback request (520, p1 = 1)
    out = rig.exchange(command_long(520, 1.0))
    # THEN ACCEPTED and one AUTOPILOT_VERSION
    assert acks(out, 520) == [ACCEPTED] and len(rig.gcs.of_type("AUTOPILOT_VERSION", out)) == 1


def test_requests_are_answered_again_when_repeated(rig_factory):
    # GIVEN REQUEST_MESSAGE(AUTOPILOT_VERSION) sent twice within the dedupe window
    rig = rig_factory(vehicle=FakeVehicle())
    out = rig.exchange(command_long(512, 148.0)) + rig.exchange(command_long(512, 148.0))
    # THEN the message is sent twice (a query has no effect to protect)
    assert len(rig.gcs.of_type("AUTOPILOT_VERSION", out)) == 2


def test_refusals_are_reported_once_a_second_per_cause_and_all_counted(rig):
    # GIVEN 40 refused ARM_DISARMs (param1 not 0/1, each different: no duplicate) in 0.2 s
    out = []
    for k in range(40):
        rig.gcs.send(command_long(400, 2.0 + k))
        out += rig.run(0.005)
    # THEN each is ACKed DENIED and counted, but one STATUSTEXT says so, the rest counted
    assert acks(out, 400) == [DENIED] * 40
    assert len([t for t in rig.gcs.statustexts(out) if "command 400 refused" in t]) == 1
    c = rig.gl.counters
    assert c.commands_refused == 40 and c.warnings_suppressed == 39
    # AND another cause is reported at once; the same cause again after 1 s
    out = rig.exchange(command_long(31012, 7.0))  # the adaptation switch with a bad param1
    assert any("command 31012 refused" in t for t in rig.gcs.statustexts(out))
    out = rig.run(1.0) + rig.exchange(command_long(400, 99.0))
    assert any("command 400 refused" in t for t in rig.gcs.statustexts(out))

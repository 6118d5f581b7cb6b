"""The mission protocol: upload with checks, timeouts and retries, download, clear, current,
MISSION_ITEM_REACHED; items are the controller events of ``controller.law.events``."""

from __future__ import annotations

import math

from ground_rig import acks, command_long
from pymavlink.dialects.v20 import common as mav

from controller.law.events import (
    AdaptationSwitch,
    AttitudeStep,
    HeightStep,
    RollPulses,
    encode_event,
)

EVENTS = [
    RollPulses(1_000_000, math.radians(20.0), 350_000, 4, 1_000_000, True),
    AdaptationSwitch(6_000_000, True),
    AttitudeStep(7_000_000, math.radians(5.0), 0.0, 0.0),
    HeightStep(8_000_000, 2.0),
]
NAN = math.nan


def item(seq: int, event=None, *, fields=None, frame=2, as_int=True, current=None):
    f = fields or tuple(encode_event(event))
    cmd, p1, p2, p3, p4, x, y, z = f
    cls = mav.MAVLink_mission_item_int_message if as_int else mav.MAVLink_mission_item_message
    cur = (1 if seq == 0 else 0) if current is None else current
    return cls(
        1,
        1,
        seq,
        frame,
        cmd,
        cur,
        1,
        p1,
        p2,
        p3,
        p4,
        x if as_int else float(x),
        y if as_int else float(y),
        z,
        0,
    )


def upload(rig, items: list, *, answer=True) -> list:
    """MISSION_COUNT, then answer each MISSION_REQUEST_INT with the item it asks for."""
    out = rig.exchange(mav.MAVLink_mission_count_message(1, 1, len(items), 0))
    everything = list(out)
    for _ in range(len(items) + 2):
        reqs = rig.gcs.of_type("MISSION_REQUEST_INT", out)
        if not reqs or not answer:
            break
        out = rig.exchange(items[reqs[-1].seq])
        everything += out
    return everything


def mission_acks(msgs) -> list[int]:
    return [m.type for m in msgs if m.get_type() == "MISSION_ACK"]


def test_upload_requests_every_item_and_loads_the_events(rig):
    # GIVEN four controller events as MISSION_ITEM_INTs
    out = upload(rig, [item(i, e) for i, e in enumerate(EVENTS)])
    # THEN items 0..3 were requested in order, the upload ACCEPTED, the core got the events
    assert [r.seq for r in rig.gcs.of_type("MISSION_REQUEST_INT", out)] == [0, 1, 2, 3]
    assert mission_acks(out) == [mav.MAV_MISSION_ACCEPTED]
    got = rig.vehicle.events
    assert [type(e) for e in got] == [type(e) for e in EVENTS]
    assert [e.t_us for e in got] == [e.t_us for e in EVENTS]
    assert math.isclose(got[0].amplitude_rad, EVENTS[0].amplitude_rad, rel_tol=1e-6)
    assert (got[0].width_us, got[0].count, got[0].gap_us, got[0].alternate) == (
        350_000,
        4,
        1_000_000,
        True,
    )
    assert got[1].enabled and math.isclose(got[3].height_m, 2.0)


def test_float_mission_items_are_accepted(rig):
    # GIVEN the same events as the float MISSION_ITEM (x = time in µs as float32)
    out = upload(rig, [item(i, e, as_int=False) for i, e in enumerate(EVENTS)])
    # THEN the upload is ACCEPTED with the same times
    assert mission_acks(out) == [mav.MAV_MISSION_ACCEPTED]
    assert [e.t_us for e in rig.vehicle.events] == [e.t_us for e in EVENTS]


def test_an_item_in_another_frame_is_refused_unsupported_frame(rig):
    # GIVEN item 1 in MAV_FRAME_GLOBAL (0)
    items = [item(0, EVENTS[0]), item(1, EVENTS[1], frame=0)]
    out = upload(rig, items)
    # THEN MISSION_ACK UNSUPPORTED_FRAME naming item 1; the core's mission untouched
    assert mission_acks(out) == [mav.MAV_MISSION_UNSUPPORTED_FRAME]
    assert rig.vehicle.count("load_mission") == 0
    assert any("item 1" in t and "frame 0" in t for t in rig.gcs.statustexts(out))


def test_a_waypoint_is_refused_unsupported(rig):
    # GIVEN a NAV_WAYPOINT (16) item
    out = upload(rig, [item(0, fields=(16, 0.0, 0.0, 0.0, 0.0, 0, 0, 10.0))])
    # THEN UNSUPPORTED: only MAV_CMD_USER_1..4 carry controller events
    assert mission_acks(out) == [mav.MAV_MISSION_UNSUPPORTED]


def test_a_nan_in_a_used_parameter_is_refused_naming_it(rig):
    # GIVEN an attitude step whose roll (param1) is NaN
    out = upload(rig, [item(0, fields=(31010, NAN, 0.0, 0.0, 0.0, 1000, 0, 0.0))])
    # THEN INVALID_PARAM1
    assert mission_acks(out) == [mav.MAV_MISSION_INVALID_PARAM1]


def test_a_nan_in_an_unused_field_is_ignored(rig):
    # GIVEN an attitude step with NaN in the unused param4 and z (as QGC sends them)
    out = upload(rig, [item(0, fields=(31010, 5.0, 0.0, 0.0, NAN, 1000, 0, NAN))])
    # THEN it is ACCEPTED
    assert mission_acks(out) == [mav.MAV_MISSION_ACCEPTED]
    assert math.isclose(rig.vehicle.events[0].roll_rad, math.radians(5.0), rel_tol=1e-6)


def test_items_out_of_time_order_are_refused_invalid_x(rig):
    # GIVEN item 1 earlier than item 0
    items = [item(0, EVENTS[1]), item(1, EVENTS[0])]
    out = upload(rig, items)
    # THEN INVALID_PARAM5_X
    assert mission_acks(out) == [mav.MAV_MISSION_INVALID_PARAM5_X]


def test_roll_pulses_with_zero_count_are_refused_invalid_param3(rig):
    # GIVEN a roll-pulse train of 0 pulses
    out = upload(rig, [item(0, fields=(31011, 20.0, 0.35, 0.0, 1.0, 1000, 0, 1.0))])
    # THEN INVALID_PARAM3
    assert mission_acks(out) == [mav.MAV_MISSION_INVALID_PARAM3]


def test_an_unanswered_request_is_repeated_then_the_upload_abandoned(rig_factory):
    # GIVEN item timeout 0.25 s, 5 retries, and a ground station that never sends items
    rig = rig_factory(mission_item_timeout_s=0.25, mission_retries=5)
    out = upload(rig, [item(0, EVENTS[0])], answer=False) + rig.run(2.0)
    # THEN item 0 is asked for 6 times, 0.25 s apart, then OPERATION_CANCELLED; no mission
    assert [r.seq for r in rig.gcs.of_type("MISSION_REQUEST_INT", out)] == [0] * 6
    assert mission_acks(out) == [mav.MAV_MISSION_OPERATION_CANCELLED]
    assert rig.vehicle.count("load_mission") == 0


def test_a_late_answer_after_a_repeated_request_completes_the_upload(rig):
    # GIVEN item 0 answered only after the vehicle asked again (0.3 s)
    out = rig.exchange(mav.MAVLink_mission_count_message(1, 1, 2, 0)) + rig.run(0.3)
    assert [r.seq for r in rig.gcs.of_type("MISSION_REQUEST_INT", out)] == [0, 0]
    # WHEN item 0 arrives twice (both requests answered), then item 1
    out = rig.exchange(item(0, EVENTS[0])) + rig.exchange(item(0, EVENTS[0]))
    out += rig.exchange(item(1, EVENTS[1]))
    # THEN the duplicate is ignored and the mission loads
    assert mission_acks(out) == [mav.MAV_MISSION_ACCEPTED]
    assert len(rig.vehicle.events) == 2 and rig.gl.counters.mission_duplicates == 1


def test_a_mission_larger_than_allowed_is_refused_no_space(rig_factory):
    # GIVEN max_mission_items = 3
    rig = rig_factory(max_mission_items=3)
    out = rig.exchange(mav.MAVLink_mission_count_message(1, 1, 4, 0))
    # THEN a 4-item upload gets NO_SPACE at once
    assert mission_acks(out) == [mav.MAV_MISSION_NO_SPACE]


def test_a_mission_the_core_refuses_is_denied(rig):
    # GIVEN a core that refuses new missions (flying one)
    rig.vehicle.refuse["load_mission"] = "mission running"
    out = upload(rig, [item(0, EVENTS[0])])
    # THEN MISSION_ACK DENIED with the reason
    assert mission_acks(out) == [mav.MAV_MISSION_DENIED]
    assert any("mission running" in t for t in rig.gcs.statustexts(out))


def test_download_gives_back_the_uploaded_items(rig):
    # GIVEN an uploaded mission
    items = [item(i, e) for i, e in enumerate(EVENTS)]
    upload(rig, items)
    # WHEN it is downloaded item by item
    out = rig.exchange(mav.MAVLink_mission_request_list_message(1, 1, 0))
    count = rig.gcs.of_type("MISSION_COUNT", out)[0].count
    got = []
    for seq in range(count):
        got += rig.gcs.of_type(
            "MISSION_ITEM_INT", rig.exchange(mav.MAVLink_mission_request_int_message(1, 1, seq, 0))
        )
    # THEN the items equal the uploaded ones (command, params, x, z), item 0 current
    assert count == 4
    fields = ("command", "frame", "param1", "param2", "param3", "param4", "x", "z")
    for a, b in zip(got, items):
        assert all(math.isclose(getattr(a, f), getattr(b, f), rel_tol=1e-6) for f in fields)
    assert [g.current for g in got] == [1, 0, 0, 0]


def test_clear_all_clears_the_mission(rig):
    # GIVEN an uploaded mission
    upload(rig, [item(0, EVENTS[0])])
    # WHEN MISSION_CLEAR_ALL arrives
    out = rig.exchange(mav.MAVLink_mission_clear_all_message(1, 1, 0))
    # THEN ACCEPTED, the core's mission is empty and MISSION_CURRENT says NO_MISSION
    assert mission_acks(out) == [mav.MAV_MISSION_ACCEPTED] and rig.vehicle.events == []
    assert rig.gcs.of_type("MISSION_CURRENT", out)[-1].mission_state == mav.MISSION_STATE_NO_MISSION


def test_set_current_answers_with_mission_current(rig):
    # GIVEN a four-item mission
    upload(rig, [item(i, e) for i, e in enumerate(EVENTS)])
    # WHEN MISSION_SET_CURRENT 2 arrives, then 9 (no such item)
    ok = rig.exchange(mav.MAVLink_mission_set_current_message(1, 1, 2))
    bad = rig.exchange(mav.MAVLink_mission_set_current_message(1, 1, 9))
    # THEN MISSION_CURRENT says 2 both times; the bad one is explained
    assert rig.gcs.of_type("MISSION_CURRENT", ok)[-1].seq == 2
    assert rig.gcs.of_type("MISSION_CURRENT", bad)[-1].seq == 2
    assert any("9 does not exist" in t for t in rig.gcs.statustexts(bad))


def test_do_set_mission_current_command_is_acked(rig):
    # GIVEN a four-item mission
    upload(rig, [item(i, e) for i, e in enumerate(EVENTS)])
    # WHEN DO_SET_MISSION_CURRENT 3
    out = rig.exchange(command_long(224, 3.0))
    # THEN ACCEPTED and MISSION_CURRENT 3
    assert acks(out, 224) == [0] and rig.gcs.of_type("MISSION_CURRENT", out)[-1].seq == 3


def test_reached_items_are_reported_in_order_with_the_current_item(rig):
    # GIVEN a mission of items at 0.1 s, 0.2 s, 0.3 s, started and armed
    events = [AttitudeStep(100_000 * (i + 1), 0.0, 0.0, 0.0) for i in range(3)]
    upload(rig, [item(i, e) for i, e in enumerate(events)])
    rig.exchange(command_long(400, 1.0))
    rig.exchange(command_long(176, 1.0, 4.0, 4.0))
    # WHEN 0.5 s pass
    out = rig.run(0.5)
    # THEN MISSION_ITEM_REACHED 0, 1, 2, and MISSION_CURRENT ends on the last, COMPLETE
    assert [m.seq for m in rig.gcs.of_type("MISSION_ITEM_REACHED", out)] == [0, 1, 2]
    last = rig.gcs.of_type("MISSION_CURRENT", out)[-1]
    assert (last.seq, last.total, last.mission_state) == (2, 3, mav.MISSION_STATE_COMPLETE)


def test_fence_uploads_are_unsupported_and_fence_downloads_empty(rig):
    # GIVEN fence (mission_type 1) requests
    up = rig.exchange(mav.MAVLink_mission_count_message(1, 1, 3, 1))
    down = rig.exchange(mav.MAVLink_mission_request_list_message(1, 1, 1))
    # THEN the upload is UNSUPPORTED and the download has 0 items
    assert mission_acks(up) == [mav.MAV_MISSION_UNSUPPORTED]
    assert rig.gcs.of_type("MISSION_COUNT", down)[0].count == 0


def test_an_empty_upload_clears_the_mission(rig):
    # GIVEN a loaded mission
    upload(rig, [item(0, EVENTS[0])])
    # WHEN a MISSION_COUNT of 0 arrives
    out = rig.exchange(mav.MAVLink_mission_count_message(1, 1, 0, 0))
    # THEN the mission is cleared and the upload ACCEPTED
    assert mission_acks(out) == [mav.MAV_MISSION_ACCEPTED] and rig.vehicle.events == []


def test_items_beyond_the_mission_files_ranges_are_refused_naming_the_parameter(rig):
    # GIVEN items a mission file would refuse (controller.law.events.LIMITS, the one schema):
    # a 1e30° roll-pulse amplitude, a 720° roll step, a 1e6 m height step
    cases = [
        ((31011, 1e30, 0.35, 2.0, 1.0, 1000, 0, 1.0), mav.MAV_MISSION_INVALID_PARAM1),
        ((31010, 720.0, 0.0, 0.0, 0.0, 1000, 0, 0.0), mav.MAV_MISSION_INVALID_PARAM1),
        ((31013, 1e6, 0.0, 0.0, 0.0, 1000, 0, 0.0), mav.MAV_MISSION_INVALID_PARAM1),
        ((31011, 20.0, 120.0, 2.0, 1.0, 1000, 0, 1.0), mav.MAV_MISSION_INVALID_PARAM2),
    ]
    for fields, code in cases:
        out = upload(rig, [item(0, fields=fields)])
        # THEN each upload is refused with the field's code, and a STATUSTEXT names the range
        assert mission_acks(out) == [code], fields
        texts = "".join(m.text for m in out if m.get_type() == "STATUSTEXT")
        assert "outside the allowed range" in texts, texts
    # AND the largest values a mission file allows are accepted
    ok = (31011, 90.0, 60.0, 1000.0, 60.0, 1000, 0, 1.0)
    assert mission_acks(upload(rig, [item(0, fields=ok)])) == [mav.MAV_MISSION_ACCEPTED]

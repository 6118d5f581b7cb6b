"""Missions both ways (the mission file's mission downloadable, past items warned about) and
PX4's mode names in every message."""

from __future__ import annotations

from contextlib import contextmanager

import pytest
from ground_rig import acks, command_long, make_rig
from pymavlink.dialects.v20 import common as mav

from controller.core.flight_core import FlightCore
from controller.core.setup import VehicleSetup
from controller.core.vehicle_api import MODE_HOLD, FlightMode
from controller.law.events import AdaptationSwitch, HeightStep, RollPulses, encode_event
from controller.vehicle.ground_link import GroundLink

FILE_EVENTS = (
    RollPulses(2_000_000, 0.35, 350_000, 4, 1_000_000, True),
    AdaptationSwitch(9_000_000, True),
    HeightStep(11_000_000, 2.0),
)


def _download(rig) -> list:
    out = rig.exchange(mav.MAVLink_mission_request_list_message(1, 1, 0))
    counts = rig.gcs.of_type("MISSION_COUNT", out)
    assert counts, [m.get_type() for m in out]
    items = []
    for seq in range(counts[0].count):
        items += rig.gcs.of_type(
            "MISSION_ITEM_INT", rig.exchange(mav.MAVLink_mission_request_int_message(1, 1, seq, 0)))
    return items


@contextmanager
def core_rig(core: FlightCore):
    """A rig whose ground link serves the real flight core (the fake only keeps the clock)."""
    rig, close = make_rig()
    gl = GroundLink([rig.gcs.url], core)
    rig.gl.close()
    rig.gl = gl
    rig.run(0.01)
    try:
        yield rig
    finally:
        gl.close()
        close()


def test_the_mission_files_mission_downloads_like_an_uploaded_one():
    # GIVEN the flight core of a mission file's events (loaded at start, never uploaded)
    with core_rig(FlightCore(VehicleSetup(events=FILE_EVENTS))) as rig:
        # WHEN a ground station downloads the mission (MAVProxy's "wp list")
        items = _download(rig)
    # THEN it gets every item, encoded as an upload would carry it
    assert len(items) == len(FILE_EVENTS)
    for got, ev in zip(items, FILE_EVENTS):
        f = encode_event(ev)
        assert (got.command, got.x, got.z) == (f.command, f.x, f.z)
        assert got.param1 == pytest.approx(f.param1)


def test_flight_core_reports_the_mission_it_was_built_with():
    assert FlightCore(VehicleSetup(events=FILE_EVENTS)).mission_events() == FILE_EVENTS


def test_an_upload_with_items_already_past_is_accepted_with_a_warning(rig):
    # GIVEN a vehicle flying for 1.5 s of mission time
    rig.exchange(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    rig.run(1.5)
    # WHEN a mission whose first item is at 0.5 s is uploaded
    events = [AdaptationSwitch(500_000, True), HeightStep(3_000_000, 2.0)]
    out = rig.exchange(mav.MAVLink_mission_count_message(1, 1, len(events), 0))
    for seq, ev in enumerate(events):
        f = encode_event(ev)
        out += rig.exchange(mav.MAVLink_mission_item_int_message(
            1, 1, seq, 2, f.command, 0, 1, f.param1, f.param2, f.param3, f.param4, f.x, f.y,
            f.z, 0))
    # THEN it is accepted, and a warning names the past item and the mission time
    assert [m.type for m in rig.gcs.of_type("MISSION_ACK", out)] == [mav.MAV_MISSION_ACCEPTED]
    texts = rig.gcs.statustexts(out)
    assert any("item 0 at 0.5 s already past" in t and "run at once" in t for t in texts), texts


def test_an_upload_before_the_flight_gives_no_warning(rig):
    events = [AdaptationSwitch(0, True)]
    out = rig.exchange(mav.MAVLink_mission_count_message(1, 1, 1, 0))
    f = encode_event(events[0])
    out += rig.exchange(mav.MAVLink_mission_item_int_message(
        1, 1, 0, 2, f.command, 0, 1, f.param1, f.param2, f.param3, f.param4, f.x, f.y, f.z, 0))
    assert not any("already past" in t for t in rig.gcs.statustexts(out))


def test_a_refused_mode_is_named_as_px4_names_it():
    # GIVEN the real flight core (it has no position controller)
    with core_rig(FlightCore(VehicleSetup())) as rig:
        # WHEN MAVProxy's "mode ALTCTL" arrives (DO_SET_MODE, main mode 2)
        out = rig.exchange(command_long(mav.MAV_CMD_DO_SET_MODE, 1.0, 2.0, 0.0))
        texts = rig.gcs.statustexts(out)
    # THEN it is DENIED and the text says ALTCTL (not FlightMode(main=2, sub=0))
    assert acks(out, mav.MAV_CMD_DO_SET_MODE) == [mav.MAV_RESULT_DENIED]
    text = " ".join(texts)
    assert "ALTCTL" in text and "FlightMode" not in text, text
    assert "STABILIZED" in text and "LOITER" in text


@pytest.mark.parametrize("mode, name", [
    (FlightMode(2), "ALTCTL"), (FlightMode(3), "POSCTL"), (FlightMode(6), "OFFBOARD"),
    (FlightMode(4, 4), "MISSION"), (MODE_HOLD, "LOITER"), (FlightMode(4, 6), "LAND"),
    (FlightMode(7), "STABILIZED"), (FlightMode(8), "RATTITUDE"),
])
def test_mode_names_are_pymavlinks_px4_names(mode, name):
    from pymavlink import mavutil

    assert str(mode) == name
    assert mavutil.interpret_px4_mode(1, mode.custom_mode) == name


def test_accepted_mode_change_and_disarm_are_announced_as_info(rig):
    rig.exchange(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    out = rig.exchange(command_long(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 3.0), seconds=0.03)
    out += rig.exchange(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.0), seconds=0.03)
    out += rig.exchange(command_long(31012, 1.0), seconds=0.03)  # adaptation on
    infos = [m.text for m in rig.gcs.of_type("STATUSTEXT", out)
             if m.severity == mav.MAV_SEVERITY_INFO]
    assert infos == ["Flight mode: LOITER", "Disarmed by external command",
                     "Adaptation on (MRAC)"]

"""Mission files: the shipped ones load, defaults fill in, and every kind of mistake is named."""

from __future__ import annotations

import math

import pytest
from bad_missions import BAD

from controller.law.events import AdaptationSwitch, RollPulses
from missions.mission_file import MissionError, load_mission, parse_mission, shipped_missions
from plant.model.events import AttachPayload

GOOD = """
[mission]
name = "t"
duration_s = 10.0
seed = 3

[[event]]
t_s = 1.0
action = "roll_pulses"
amplitude_deg = 20.0
width_s = 0.35
count = 2
gap_s = 1.0

[[event]]
t_s = 4.0
action = "attach_payload"
mass_kg = 0.08
position_m = [0.1237, 0.1237, 0.0]

[[event]]
t_s = 5.0
action = "adaptation"
enabled = true
"""


def test_every_shipped_mission_loads_and_builds_both_setups():
    # GIVEN the missions shipped in the package WHEN loaded THEN both ends get a setup
    names = shipped_missions()
    assert {"flight-test-1", "flight-test-2", "nominal-pulses"} <= set(names)
    for name in names:
        m = load_mission(name)
        assert m.plant_setup().duration_s == m.duration_s
        assert m.vehicle_setup().events == m.controller_events


def test_events_are_split_between_plant_and_controller_in_integer_microseconds():
    m = parse_mission(GOOD)
    assert m.plant_events == (AttachPayload(4_000_000, 0.08, (0.1237, 0.1237, 0.0)),)
    pulses, switch = m.controller_events
    assert isinstance(pulses, RollPulses) and isinstance(switch, AdaptationSwitch)
    assert (pulses.t_us, pulses.width_us, pulses.gap_us, pulses.count) == (
        1_000_000,
        350_000,
        1_000_000,
        2,
    )
    assert pulses.amplitude_rad == pytest.approx(math.radians(20.0), rel=1e-7)
    assert pulses.alternate is True  # the default


def test_defaults_are_filled_in():
    m = parse_mission(GOOD)
    assert (m.mode, m.link, m.start, m.start_height_m, m.rate_hz, m.law) == (
        "lockstep",
        "udp",
        "hover",
        1.5,
        1000,
        "paper",
    )


def test_the_mission_as_run_loads_back_to_the_same_mission():
    # GIVEN a mission WHEN written with every default THEN reading it back changes nothing
    m = parse_mission(GOOD, source="good.toml")
    again = parse_mission(m.to_toml(), source="as-run.toml")
    assert again.plant_setup() == m.plant_setup()
    assert again.vehicle_setup().design == m.vehicle_setup().design
    assert again.controller_events == m.controller_events
    assert again.plant_events == m.plant_events


@pytest.mark.parametrize("kind", sorted(BAD))
def test_each_kind_of_mistake_names_file_key_value_and_rule(kind):
    text, words = BAD[kind]
    # GIVEN a mission file with one mistake WHEN parsed THEN the error names what is wrong
    with pytest.raises(MissionError) as err:
        parse_mission(text, source="bad.toml")
    message = str(err.value)
    assert message.startswith("bad.toml"), message
    for word in words:
        assert word in message, f"{kind}: {word!r} not in {message!r}"


def test_an_unknown_mission_name_lists_the_shipped_ones():
    with pytest.raises(MissionError, match="flight-test-1"):
        load_mission("flight-test-9")


def test_a_file_that_is_not_utf8_is_named_with_the_byte_offset(tmp_path):
    # GIVEN a mission whose name holds a Latin-1 byte (0xE9) at byte offset 19, line 2
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'[mission]\nname = "d\xe9mo"\nduration_s = 1.0\n')
    # WHEN loaded THEN a MissionError (not a traceback) names the file, byte and offset
    with pytest.raises(MissionError) as err:
        load_mission(path)
    message = str(err.value)
    for word in (str(path), "not UTF-8", "0xe9", "byte offset 19", "line 2"):
        assert word in message, message


def test_a_directory_is_named_as_a_directory_not_a_missing_file(tmp_path):
    # GIVEN a directory named like a mission WHEN loaded THEN the error says what it is
    folder = tmp_path / "flight.toml"
    folder.mkdir()
    with pytest.raises(MissionError, match="is a directory") as err:
        load_mission(folder)
    assert "no such file" not in str(err.value)

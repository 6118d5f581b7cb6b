"""What ArduCopter flies (``missions.ardupilot_flight``), checked without a build: the plant
it gets for a scorecard cell."""

from __future__ import annotations

from missions.ardupilot_flight import TAKEOFF_S, ardupilot_plant_setup
from missions.evaluate_matrix import SCENARIOS, mission_text
from missions.mission_file import parse_mission


def test_plant_for_ardupilot_shifts_events_by_the_takeoff():
    # GIVEN the payload scenario (80 g attached at mission time 1 s)
    payload = next(s for s in SCENARIOS if s.name == "payload")
    mission = parse_mission(mission_text(payload, "paper", False), source="cell.toml")
    setup = ardupilot_plant_setup(mission)
    # THEN the plant is ArduCopter's: quad-X order, on the ground, 1 kHz frames, no end of its
    # own, and the payload comes TAKEOFF_S after arming, i.e. at mission time 1 s
    assert (setup.geometry, setup.start, setup.rate_hz, setup.duration_s) == (
        "px4_quad_x", "ground", 1000, None)
    (ev,) = setup.events
    assert ev.t_us == round((1.0 + TAKEOFF_S) * 1e6)
    assert mission.plant_events[0].t_us == 1_000_000


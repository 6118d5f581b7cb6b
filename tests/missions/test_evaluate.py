"""The scenario matrix: repeatable scorecards, and the comparison it exists for."""

from __future__ import annotations

import json

import pytest

from missions.evaluate import run_matrix
from missions.evaluate_matrix import LAWS, SCENARIOS, mission_text
from missions.mission_file import parse_mission


@pytest.fixture(scope="module")
def payload_cards(tmp_path_factory):
    # GIVEN the payload scenario WHEN the matrix flies it twice with two jobs
    a = run_matrix(tmp_path_factory.mktemp("a"), 2, ["payload"], progress=None)
    b = run_matrix(tmp_path_factory.mktemp("b"), 2, ["payload"], progress=None)
    return a, b


def test_every_cell_of_the_matrix_is_a_valid_mission():
    for scenario in SCENARIOS:
        for _label, law, adaptive in LAWS:
            m = parse_mission(mission_text(scenario, law, adaptive), source="cell.toml")
            assert m.law == law and m.link == "memory" and m.mode == "lockstep"


def test_the_scorecard_is_the_same_twice(payload_cards):
    a, b = payload_cards
    # THEN the two scorecards are identical (nothing in them depends on the machine's speed)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_the_payload_offset_separates_integral_action_from_none(payload_cards):
    (card,) = payload_cards[0]["scenarios"]
    r = card["results"]
    # THEN the laws without integral action hold the payload's offset (~6 deg of tilt), the
    # adaptive law and PX4's rate integrators remove it
    assert r["paper-baseline"]["hover_tilt_deg"] > 5.0
    assert r["lee"]["hover_tilt_deg"] > 5.0
    assert r["paper"]["hover_tilt_deg"] < 1.5
    assert r["px4"]["hover_tilt_deg"] < 1.5

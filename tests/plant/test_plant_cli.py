"""``quadhil plant`` options: the setup a mission file and the flags give."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from missions import plant_cli as cli
from plant.model.events import AttachPayload

ROOT = Path(__file__).resolve().parents[2]
MISSION = ROOT / "missions" / "data" / "flight_test_2.toml"


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    return p.parse_args(argv)


def test_mission_file_gives_the_setup_and_flags_override_it():
    # GIVEN flight test 2 and --seed 9 WHEN the setup is built THEN it has the mission's
    # payload event and duration, and seed 9
    setup = cli.build_setup(_args("--mission", str(MISSION), "--seed", "9"))
    assert setup.seed == 9 and setup.duration_s == 14.0
    assert setup.events == (AttachPayload(1_000_000, 0.08, (0.1237, 0.1237, 0.0)),)
    assert (setup.rate_hz, setup.geometry, setup.start) == (1000, "paper", "hover")


def test_px4_preset_and_explicit_flags():
    # GIVEN --px4 WHEN built THEN 250 Hz (4 physics sub-steps), quad-X order, ground start;
    # an explicit --rate-hz wins over the preset
    setup = cli.build_setup(_args("--px4"))
    assert (setup.rate_hz, setup.substeps, setup.geometry, setup.start) == (
        250, 4, "px4_quad_x", "ground")
    assert cli.build_setup(_args("--px4", "--rate-hz", "500")).rate_hz == 500


def test_bad_flag_value_is_refused_by_the_setup():
    # GIVEN a hover start below the airframe's legs WHEN built THEN the setup names it
    with pytest.raises(ValueError, match="start_height_m"):
        cli.build_setup(_args("--start-height-m", "0.01"))


def test_the_mission_files_mode_and_policy_fly_unless_a_flag_says_otherwise(tmp_path):
    # GIVEN a mission asking for real time with the px4 policy
    mission = tmp_path / "rt.toml"
    mission.write_text('[mission]\nduration_s = 1.0\nmode = "realtime"\npolicy = "px4"\n')
    # WHEN the plant's link choices are made THEN the mission's, flags winning over it;
    # without a mission: lockstep, strict
    assert cli.link_choices(_args("--mission", str(mission))) == ("realtime", "px4")
    assert cli.link_choices(_args("--mission", str(mission), "--mode", "lockstep",
                                  "--policy", "strict")) == ("lockstep", "strict")
    assert cli.link_choices(_args()) == ("lockstep", "strict")
    assert cli.link_choices(_args("--px4")) == ("lockstep", "px4")

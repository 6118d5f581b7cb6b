"""The verdict of a flight (``missions.verdict``): judged from the truth and the link, and
what ``quadhil run`` does with it."""

from __future__ import annotations

import json
import math

import numpy as np

from missions.metrics import Telemetry
from missions.verdict import (
    ABORTED,
    LINK_LOST,
    LOST_CONTROL,
    OK,
    FlightVerdict,
    LinkHealth,
    judge_flight,
)

RATE_HZ = 1000


def _telemetry(
    roll_deg: np.ndarray, height_m: float | np.ndarray = 1.5, height_sp_m: float = 1.5
) -> Telemetry:
    """A flight commanded level (q_c = identity) that rolls by ``roll_deg`` [deg] per tick."""
    n = len(roll_deg)
    half = np.radians(roll_deg) / 2
    zeros, ones = np.zeros(n), np.ones(n)
    return Telemetry(
        {
            "t_s": np.arange(n) / RATE_HZ,
            "true_qw": np.cos(half),
            "true_qx": np.sin(half),
            "true_qy": zeros,
            "true_qz": zeros,
            "cmd_qw": ones,
            "cmd_qx": zeros,
            "cmd_qy": zeros,
            "cmd_qz": zeros,
            "height_m": np.broadcast_to(height_m, (n,)).astype(float),
            "height_sp_m": np.full(n, height_sp_m),
        }
    )


def test_a_flight_that_tracks_its_command_is_ok():
    # GIVEN 3 s within 10° of the command (a paper-sized pulse) THEN ok, no reason, no time
    v = judge_flight(_telemetry(10 * np.sin(np.arange(3000) / 300)))
    assert v == FlightVerdict(OK) and v.ok and v.line() == "ok"


def test_a_sustained_error_beyond_the_limit_is_lost_control_from_its_first_tick():
    # GIVEN level for 1 s, then a roll growing at 180°/s up to a flip
    roll = np.concatenate([np.zeros(1000), np.minimum(180.0, np.arange(1, 2001) * 0.18)])
    v = judge_flight(_telemetry(roll))
    # THEN lost control, dated at the first tick above 60° (60° / 0.18° a tick after 1 s)
    assert v.status == LOST_CONTROL
    assert math.isclose(v.t_s, 1.0 + 334 / RATE_HZ - 1 / RATE_HZ, abs_tol=1e-9)
    assert "60°" in v.reason and "180.0°" in v.reason
    assert v.line().startswith("lost control at t = 1.333 s: attitude error")


def test_a_short_spike_beyond_the_limit_is_not_a_loss_of_control():
    # GIVEN 0.2 s at 70° (shorter than the 0.25 s the limit allows) THEN ok
    roll = np.zeros(3000)
    roll[1000:1200] = 70.0
    assert judge_flight(_telemetry(roll)).ok
    roll[1000:1300] = 70.0  # 0.3 s: lost control
    assert judge_flight(_telemetry(roll)).status == LOST_CONTROL


def test_a_non_finite_true_attitude_is_a_loss_of_control():
    roll = np.zeros(2000)
    tel = _telemetry(roll)
    q = tel.column("true_qw")
    q[1500:] = np.nan
    v = judge_flight(tel)
    assert v.status == LOST_CONTROL and v.t_s == 1.5 and "not a number" in v.reason


def test_coming_down_to_the_ground_with_the_setpoint_in_the_air_is_a_loss_of_control():
    # GIVEN level attitude, height 1.5 m falling to 0.05 m at t = 2 s, setpoint 1.5 m
    h = np.concatenate([np.full(2000, 1.5), np.full(1000, 0.05)])
    v = judge_flight(_telemetry(np.zeros(3000), h))
    assert v.status == LOST_CONTROL and v.t_s == 2.0 and "ground" in v.reason
    # AND a vehicle that never flew (ground start, not yet taken off) is not
    assert judge_flight(_telemetry(np.zeros(3000), 0.05)).ok


def test_a_link_loss_wins_over_the_fall_it_caused():
    roll = np.concatenate([np.zeros(1000), np.full(1000, 150.0)])
    link = LinkHealth.from_plant_summary(
        {"verdict": {"status": LINK_LOST, "reason": "rotors stopped", "t_s": 0.9}}
    )
    v = judge_flight(_telemetry(roll), link=link)
    assert v == FlightVerdict(LINK_LOST, "plant: rotors stopped", 0.9)
    # AND a plant summary without a link loss says the link held
    assert LinkHealth.from_plant_summary({"verdict": {"status": OK}}) == LinkHealth()


def test_an_aborted_run_is_aborted_unless_the_part_flown_lost_control():
    tel = _telemetry(np.zeros(500))
    v = judge_flight(tel, aborted="stopped by SIGTERM")
    assert v.status == ABORTED and v.t_s == 0.499 and v.reason == "stopped by SIGTERM"
    flipped = _telemetry(np.concatenate([np.zeros(200), np.full(300, 120.0)]))
    assert judge_flight(flipped, aborted="stopped").status == LOST_CONTROL


def test_the_record_round_trips_through_its_json_form_and_refuses_unknown_statuses():
    v = FlightVerdict(LOST_CONTROL, "why", 1.25)
    assert FlightVerdict.from_dict(json.loads(json.dumps(v.as_dict()))) == v
    try:
        FlightVerdict("fine")
    except ValueError as exc:
        assert "'fine'" in str(exc)
    else:
        raise AssertionError("an unknown status was accepted")


BEYOND_AUTHORITY = """
[mission]
name = "beyond-authority"
duration_s = 2.5
seed = 1
link = "memory"

[[event]]
t_s = 1.0
action = "disturbance"
torque_N_m = [2.0, 0.0, 0.0]
duration_s = 0.5
"""


def test_quadhil_run_of_a_mission_that_must_lose_control_exits_1_saying_so(tmp_path, capsys):
    # GIVEN a 2 N m roll torque for 0.5 s (twice the rotors' roll authority, about 1 N m)
    from missions.cli import main

    path = tmp_path / "beyond.toml"
    path.write_text(BEYOND_AUTHORITY)
    # WHEN `quadhil run` flies it
    rc = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    # THEN exit 1, metrics.json's status is lost control (after the torque began), and the
    # last line of stderr says so
    assert rc == 1
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["status"] == LOST_CONTROL
    assert 1.0 < metrics["verdict"]["t_s"] < 2.5
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("quadhil run: beyond-authority: lost control at t = ")

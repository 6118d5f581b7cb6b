"""The real PX4 SITL (``PX4_SITL_BUILD``) flying our plant: one take-off, hover and landing
per seed, ten seeds, two PX4 instances at once; what the plant's truth did and how far
EKF2 was from it, from PX4's own ULog (pyulog).

EKF2's heading after its in-flight magnetometer alignment (a yaw reset at about 1.5 m of
climb, from its low-pass filtered field while the vehicle still sways) is off by up to
~2° for some seeds and recovers only slowly (EKF2 trusts the magnetometer little); the plant
cannot change that, so after take-off (hover, flight) the heading is held to 2.5° and the
tilt to 1°; on the ground before arming the whole attitude to 1°.
"""

from __future__ import annotations

import os
import shutil

import pytest

from missions.px4_check import TAKEOFF_M, fly_checks
from missions.px4_sitl import ENV_BUILD, px4_skip_reason

_reason = px4_skip_reason()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(_reason is not None, reason=str(_reason))]

SEEDS = tuple(range(10))
ACCEPTANCE_SEED = 0  # its flight hovers 10 s
HOVER_S = 4.0  # the other seeds


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    out = tmp_path_factory.mktemp("px4")
    reps = fly_checks(os.environ[ENV_BUILD], str(out), SEEDS, {ACCEPTANCE_SEED: 10.0},
                      default_hover_s=HOVER_S, jobs=2)
    yield reps
    shutil.rmtree(out, ignore_errors=True)


def _report(reports, seed):
    rep = reports[seed]
    assert "error" not in rep, f"seed {seed}: {rep.get('error')}"
    return rep


def test_px4_takes_off_hovers_and_lands_on_the_plant(reports):
    # GIVEN PX4 (none_iris) on our plant (TCP lockstep, 250 Hz, quad-X, ground start)
    # WHEN MAVSDK arms it, takes off to 2.5 m, waits 10 s and lands it
    # THEN it armed, hovered 10 s with the true height above the take-off point within
    # 0.3 m of 2.5 m and the tilt below 2°, landed and disarmed itself, in that order
    rep = _report(reports, ACCEPTANCE_SEED)
    ph = rep["phases_us"]
    assert ph["t_ready_us"] < ph["t_arm_us"] < ph["t_hover_us"] < ph["t_land_us"]
    assert ph["t_land_us"] < ph["t_disarm_us"] <= ph["t_end_us"]
    assert rep["hover_s"] >= 10.0
    lo, hi = rep["hover_height_m"]
    assert TAKEOFF_M - 0.3 < lo <= hi < TAKEOFF_M + 0.3, rep["hover_height_m"]
    assert rep["hover_tilt_max_deg"] < 2.0


@pytest.mark.parametrize("seed", SEEDS)
def test_ekf2_agrees_with_the_plant_truth(reports, seed):
    # GIVEN one PX4 flight on the plant of this seed WHEN EKF2's outputs in the ULog are set
    # against the truth PX4 logged beside them THEN on the ground before arming, in the
    # hover and in flight: height within 0.3 m of the truth's change since power-on,
    # relative altitude within 0.3 m of the true height above take-off, tilt within 1°;
    # the whole attitude within 1° on the ground, the heading within 2.5° after take-off
    # (see the module docstring)
    e = _report(reports, seed)["ekf"]
    for phase in ("ground", "hover", "flight"):
        assert e["height_m"][phase] < 0.3, (phase, e["height_m"])
        assert e["rel_alt_m"][phase] < 0.3, (phase, e["rel_alt_m"])
        assert e["tilt_deg"][phase] < 1.0, (phase, e["tilt_deg"])
    assert e["attitude_deg"]["ground"] < 1.0, e["attitude_deg"]
    assert e["heading_deg"]["hover"] < 2.5, e["heading_deg"]
    assert e["heading_deg"]["flight"] < 2.5, e["heading_deg"]

"""The real PX4 SITL (``PX4_SITL_BUILD``) flying our plant: one take-off, 10 s hover and
landing per seed, ten seeds, two PX4 instances at once; what the plant's truth did and how far
EKF2 was from it, from PX4's own ULog (pyulog). The plant waits up to 1 s for each of PX4's
replies, so the flights stay in lockstep however loaded the machine is.

Tilt is held to 1° everywhere, the whole attitude to 1° on the ground. Heading is held to
1.5° in the hover (the last 5 s of it) and 2° in flight: EKF2 fuses the magnetometer with
its own tilt estimate, and its tilt carries the accelerometer's calibration residual
(0.1–0.27° here, unobservable in a hover), which the field's 63° inclination turns into about
tan(63°) ≈ 2 times as much heading error; it resets the heading when it aligns the
magnetometer in flight (at about 1.5 m of the climb). Measured over 10 seeds: hover heading
0.2–0.9° in local runs, 1.05° once in CI (PX4 is not bit-repeatable), flight heading up to
1.5°. ``pytest -s`` prints every seed's figures.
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
ACCEPTANCE_SEED = 0  # the take-off-hover-land acceptance flight
HOVER_S = 10.0  # every seed; EKF2 is judged over the last 5 s (px4_check)


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    out = tmp_path_factory.mktemp("px4")
    reps = fly_checks(os.environ[ENV_BUILD], str(out), SEEDS, default_hover_s=HOVER_S, jobs=2)
    for seed, rep in reps.items():
        print(f"px4 seed {seed}: " + (rep["error"] if "error" in rep else " ".join(
            f"{k} " + "/".join(f"{rep['ekf'][k][p]:.2f}" for p in ("ground", "hover", "flight"))
            for k in ("height_m", "rel_alt_m", "attitude_deg", "tilt_deg", "heading_deg"))
            + f" hover {rep['hover_height_m'][0]:.3f}..{rep['hover_height_m'][1]:.3f} m "
            f"tilt {rep['hover_tilt_max_deg']:.2f} deg, {rep['real_time_factor']:.2f}x"))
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
    # relative altitude within 0.3 m of the true height above take-off; attitude within 1°
    # on the ground; tilt within 1° in the hover and in flight, heading within 1.5° in the
    # hover and 2° in flight (see the module docstring); no reply of PX4's missed (the
    # flight was in lockstep)
    rep = _report(reports, seed)
    e = rep["ekf"]
    assert rep["missing_replies"] == 0
    for phase in ("ground", "hover", "flight"):
        assert e["height_m"][phase] < 0.3, (phase, e["height_m"])
        assert e["rel_alt_m"][phase] < 0.3, (phase, e["rel_alt_m"])
    assert e["attitude_deg"]["ground"] < 1.0, e["attitude_deg"]
    assert e["tilt_deg"]["hover"] < 1.0, e["tilt_deg"]
    assert e["heading_deg"]["hover"] < 1.5, e["heading_deg"]
    assert e["tilt_deg"]["flight"] < 1.0, e["tilt_deg"]
    assert e["heading_deg"]["flight"] < 2.0, e["heading_deg"]

"""``quadhil run MISSION --autopilot px4`` and ``quadhil evaluate --laws px4-sitl``: the
real PX4 (``PX4_SITL_BUILD``) flies a mission's attitude events on our plant and the
usual outputs follow from the runner's own code."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from missions.px4_sitl import ENV_BUILD, px4_skip_reason

_reason = px4_skip_reason()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(_reason is not None, reason=str(_reason))]


def test_run_nominal_pulses_with_px4_writes_every_output(tmp_path):
    # GIVEN the shipped nominal-pulses mission WHEN `quadhil run --autopilot px4` flies it
    # THEN every output is there; telemetry.csv holds the plant's truth and PX4's estimate
    # side by side, within a few degrees of each other; metrics.json's roll steps are what
    # the metrics code makes of telemetry.csv (the code our own vehicle's runs use)
    from missions.cli import main
    from missions.metrics import Telemetry, compute_metrics
    from missions.mission_file import load_mission

    out = tmp_path / "run"
    rc = main(["run", "nominal-pulses", "--autopilot", "px4", "--px4-build",
               os.environ[ENV_BUILD], "--out", str(out), "--quiet"])
    assert rc == 0
    for name in ("telemetry.csv", "metrics.json", "flight.tlog", "px4.ulg", "plant.csv",
                 "vehicle.csv", "px4_flight.json", "mission.toml", "plots/attitude.png",
                 "plots/roll_closeup.png"):
        assert (out / name).stat().st_size > 0, name
    tel = Telemetry.from_csv(out / "telemetry.csv")
    mission = load_mission("nominal-pulses")
    assert tel.t_s[0] == 0.0 and tel.t_s[-1] == pytest.approx(mission.duration_s)
    est = tel.quat("est_")
    true = tel.quat("true_")
    assert np.isfinite(est).all()
    angle = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(est * true, axis=1)), 0, 1)))
    assert angle.max() < 5.0  # PX4's EKF2 follows the 20° pulses
    m = json.loads((out / "metrics.json").read_text())
    again = compute_metrics(tel, mission, extra={})
    assert len(m["steps"]) == 16 and m["steps"] == json.loads(json.dumps(again["steps"]))
    rises = [s["rise_time_s"] for s in m["steps"] if s["rise_time_s"] is not None]
    assert rises and all(0.05 < r < 1.0 for r in rises)
    assert m["autopilot"] == "px4" and math.isfinite(m["real_time_factor"])


def test_evaluate_flies_px4_sitl_beside_the_reimplementation(tmp_path):
    # GIVEN the nominal scenario WHEN evaluated with the real PX4 and our re-implementation
    # of its cascade THEN both have a scorecard entry with the same fields; the real PX4's
    # pulses are tracked (error well below the 20° pulse; with PX4's default gains the
    # 0.35 s pulses may end before its roll reaches 90 %, then its rise is "-") and its
    # hover is level
    from missions.evaluate import run_matrix

    card = run_matrix(tmp_path, 2, ["nominal"], progress=None, laws=["px4-sitl", "px4"],
                      builds={"px4-sitl": os.environ[ENV_BUILD]})
    res = card["scenarios"][0]["results"]
    assert card["laws"] == ["px4-sitl", "px4"] and set(res) == {"px4-sitl", "px4"}
    assert set(res["px4-sitl"]) == set(res["px4"])
    assert res["px4-sitl"]["max_err_deg"] < 15.0
    assert 0.0 <= res["px4-sitl"]["overshoot_pct"] < 50.0
    assert res["px4-sitl"]["hover_tilt_deg"] < 2.0
    assert (tmp_path / "scorecard.md").read_text().count("| px4-sitl |") == 1

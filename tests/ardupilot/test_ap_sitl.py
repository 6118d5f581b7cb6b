"""ArduCopter SITL (the real one) flies the plant over the JSON link.

Two flights of the same mission and seed, at the same time: one through ``run_mission`` in
this process, one through ``quadhil run ... --autopilot ardupilot`` (the command a user
types). ArduCopter initialises on the plant's JSON state, arms in GUIDED, takes off to 2.5 m,
holds it 10 s, lands and disarms; lockstep makes the two truth logs the same bit for bit.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil_bridge.ticklog import read_ticklog
from missions.metrics import Telemetry
from missions.mission_file import load_mission
from missions.runner import RunOptions, run_mission

pytestmark = pytest.mark.slow
MISSION = Path(__file__).with_name("ap_hover.toml")
HEIGHT_M = 2.5


@pytest.fixture(scope="module")
def flights(ardupilot_build, tmp_path_factory):
    """(in-process run dir, CLI run dir, RunResult); both flown at once."""
    root = tmp_path_factory.mktemp("ardupilot")
    cli_out = root / "cli"
    cli = subprocess.Popen(
        [sys.executable, "-m", "missions.cli", "run", str(MISSION), "--autopilot", "ardupilot",
         "--ardupilot-build", str(ardupilot_build.root), "--out", str(cli_out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    try:
        result = run_mission(load_mission(MISSION), RunOptions(
            out_dir=root / "api", progress=None, autopilot="ardupilot",
            ardupilot_build=str(ardupilot_build.root)))
        out, _ = cli.communicate(timeout=600)
    finally:
        if cli.poll() is None:
            cli.kill()
            cli.wait()
    assert cli.returncode == 0, out
    return root / "api", cli_out, result


def test_initialises_arms_takes_off_hovers_lands(flights):
    api, _, result = flights
    record = json.loads((api / "ardupilot_flight.json").read_text())
    texts = [t for _, t in record["statustext"]]
    # GIVEN ArduCopter booted on the plant's JSON state (its EKF uses the GPS it synthesises)
    assert "EKF3 IMU0 is using GPS" in texts and "Arming motors" in texts
    times = record["times_us"]
    assert times["armed"] < times["mission_start"] < times["land_cmd"] < times["disarmed"]
    # WHEN it hovers in GUIDED at the takeoff height for the mission's 10 s
    tel = result.telemetry
    assert tel.column("t_s")[-1] == pytest.approx(10.0)
    h = tel.column("height_m")
    tilt = np.degrees(2 * np.arccos(np.clip(np.abs(np.hypot(tel.column("true_qw"),
                                                             tel.column("true_qz"))), 0, 1)))
    # THEN the true height stays within 0.3 m of 2.5 m and the true tilt below 2 degrees
    assert np.max(np.abs(h - HEIGHT_M)) < 0.3, (h.min(), h.max())
    assert np.max(tilt) < 2.0
    # AND it landed and disarmed: the run's last tick has the motors at MOT_PWM_MIN, the
    # vehicle on the ground for the last 0.2 s
    head, plant = read_ticklog(api / "plant.csv")
    col = {c: i for i, c in enumerate(head)}
    assert plant[-1, col["armed"]] == 0 and plant[-2, col["armed"]] == 1
    assert np.max(-plant[-200:, col["pos_d_m"]]) < 0.1
    # AND the JSON link saw no bad input
    assert sum(record["json_link"]["bad"].values()) == 0


def test_outputs_written(flights):
    _, cli_out, result = flights
    for out in (result.out_dir, cli_out):
        for name in ("telemetry.csv", "flight.tlog", "metrics.json", "mission.toml",
                     "plant.csv", "vehicle.csv", "dataflash.BIN", "arducopter.log"):
            assert (out / name).stat().st_size > 0, out / name
        assert (out / "plots" / "attitude.png").is_file()
        m = json.loads((out / "metrics.json").read_text())
        assert m["autopilot"] == "ArduCopter SITL (JSON)"
        assert m["status"] == "ok", m["verdict"]
        assert math.isfinite(m["tracking"]["all"]["rms_vs_cmd_deg"])


def test_lockstep_two_runs_same_truth_log(flights):
    # GIVEN the same mission and seed flown twice at once (so the host's timing differs)
    api, cli_out, _ = flights
    # THEN the plant's truth logs are the same bit for bit
    assert (api / "plant.csv").read_bytes() == (cli_out / "plant.csv").read_bytes()
    a = Telemetry.from_csv(api / "telemetry.csv")
    b = Telemetry.from_csv(cli_out / "telemetry.csv")
    assert np.array_equal(a.column("height_m"), b.column("height_m"))

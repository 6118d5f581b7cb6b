"""A vehicle process that dies before its first HEARTBEAT is reported at once, naming its
exit status (MAVSDK's wait for a heartbeat used to run out its 20 s)."""

from __future__ import annotations

import time

import pytest

from missions.mission_file import parse_mission
from missions.runner import RunError, RunOptions, run_mission


def test_a_vehicle_that_dies_at_start_is_reported_at_once_with_its_status(tmp_path):
    # GIVEN a runner whose "python" is a program that exits with status 3 (so the vehicle
    # it starts dies before saying anything)
    fake = tmp_path / "python"
    fake.write_text("#!/bin/sh\nexit 3\n")
    fake.chmod(0o755)
    mission = parse_mission('[mission]\nduration_s = 1.0\nlink = "udp"\n', source="m.toml")
    options = RunOptions(out_dir=tmp_path / "out", progress=None, gcs_url=None, plots=False,
                         python=str(fake))
    # WHEN it flies
    t0 = time.monotonic()
    with pytest.raises(RunError) as err:
        run_mission(mission, options)
    took_s = time.monotonic() - t0
    # THEN it fails naming the vehicle's exit, without waiting out MAVSDK's 20 s for a
    # heartbeat (the driver asks every 0.2 s whether the vehicle still runs)
    assert "no vehicle heartbeat" in str(err.value)
    assert "the vehicle exited with status 3" in str(err.value)
    assert took_s < 10.0


def test_an_aborted_run_without_telemetry_still_writes_metrics_json_saying_aborted(tmp_path):
    # GIVEN a run cut short (a vehicle killed before its tick log reached the disk): the
    # plant's tick log, none of the vehicle's
    import json

    from hil_bridge.ticklog import TickLog
    from missions import run_outputs
    from plant.physics.plant_log import PLANT_LOG_COLUMNS

    out = tmp_path / "out"
    out.mkdir()
    log = TickLog(out / "plant.csv", PLANT_LOG_COLUMNS)
    log.append((1000,) + (0.0,) * (len(PLANT_LOG_COLUMNS) - 1))
    log.close()
    mission = parse_mission("[mission]\nduration_s = 1.0\n", source="m.toml")
    options = RunOptions(out_dir=out, progress=None, plots=False)
    # WHEN the runner builds the outputs THEN it fails (nothing to join) but metrics.json
    # says aborted, with the reason and what the plant reported
    with pytest.raises(RunError, match="the vehicle exited during the flight"):
        run_outputs.outputs(mission, out, {"plant_ticks": 1}, 2.0, options,
                        aborted="the vehicle exited during the flight (status -9)")
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "aborted" and metrics["plant_ticks"] == 1
    assert metrics["verdict"]["reason"].startswith("the vehicle exited during the flight")

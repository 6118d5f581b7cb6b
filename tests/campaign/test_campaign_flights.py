"""Campaigns flown for real (six 1.3 s flights): the local engine and a real Dask LocalCluster
give the same rows flight for flight; a worker killed mid-campaign and Ctrl-C of the local
engine lose no flight, and the rerun flies only what is missing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from campaign_helpers import without_wall, write_campaign

from missions.campaign_engine import flight_figures, fly_flight, run_campaign
from missions.campaign_file import load_campaign
from missions.campaign_pools import DaskEngine, LocalEngine, local_dask_cluster
from missions.campaign_store import RESULTS_FILE, read_rows

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def campaign_path(tmp_path_factory) -> Path:
    return write_campaign(tmp_path_factory.mktemp("campaign"))


@pytest.fixture(scope="module")
def campaign(campaign_path):
    return load_campaign(campaign_path)


@pytest.fixture(scope="module")
def local_run(campaign, tmp_path_factory):
    """The uninterrupted reference: the local engine, two processes."""
    out = tmp_path_factory.mktemp("local")
    run = run_campaign(campaign, out, LocalEngine(2), progress=None)
    return out, run, read_rows(out / RESULTS_FILE)


@pytest.fixture(scope="module")
def dask_client():
    with local_dask_cluster(2) as client:  # a real distributed.LocalCluster, 2 processes
        yield client


def test_the_local_engine_flies_every_flight_once(local_run, campaign):
    out, run, rows = local_run
    assert run.complete and run.flown == campaign.n_flights == 6 and run.resumed == 0
    assert sorted(rows) == list(range(6))
    assert [rows[k]["law"] for k in range(6)] == ["paper", "px4"] * 3
    assert all(r["status"] == "ok" and r["message"] == "" for r in rows.values())
    # the finished table is in flight order whatever order the flights landed in
    lines = (out / RESULTS_FILE).read_text().splitlines()[1:]
    assert [int(line.split(",", 1)[0]) for line in lines] == list(range(6))


def test_dask_cluster_rows_equal_the_local_engine_s_flight_for_flight(
    local_run, campaign, dask_client, tmp_path
):
    # GIVEN the same campaign WHEN flown as Dask tasks on 2 worker processes
    run = run_campaign(campaign, tmp_path, DaskEngine(client=dask_client), progress=None)
    # THEN every row equals the local engine's (but the wall time), bit for bit
    assert run.complete and run.flown == 6
    assert without_wall(read_rows(tmp_path / RESULTS_FILE)) == without_wall(local_run[2])


def test_a_worker_killed_mid_campaign_loses_no_flight(local_run, campaign, dask_client, tmp_path):
    # GIVEN a Dask campaign on 2 workers WHEN a worker process is SIGKILLed after the first row
    pids = dask_client.run(os.getpid)
    victim = max(pids.values())
    killed = []

    def kill_once(row):
        if not killed:
            os.kill(victim, signal.SIGKILL)
            killed.append(row["flight"])

    run = run_campaign(campaign, tmp_path, DaskEngine(client=dask_client), None, on_row=kill_once)
    # THEN the campaign finishes with every flight present once, the same rows as ever
    assert killed and run.complete
    lines = (tmp_path / RESULTS_FILE).read_text().splitlines()[1:]
    assert sorted(int(line.split(",", 1)[0]) for line in lines) == list(range(6))
    assert without_wall(read_rows(tmp_path / RESULTS_FILE)) == without_wall(local_run[2])
    with pytest.raises(ProcessLookupError):
        os.kill(victim, 0)


def _campaign_cli(path: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "missions.cli",
            "campaign",
            str(path),
            "--out",
            str(out),
            "--jobs",
            "1",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )


def test_ctrl_c_then_the_rerun_flies_only_the_missing_flights(local_run, campaign_path, tmp_path):
    # GIVEN `quadhil campaign` on the local engine WHEN Ctrl-C (SIGINT to its process group)
    # reaches it after its first flight
    proc = _campaign_cli(campaign_path, tmp_path)
    results = tmp_path / RESULTS_FILE
    deadline = time.monotonic() + 180.0
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and len(results.read_text().splitlines()) >= 2:
                break
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    # THEN it stops with 130 and the flights that landed are on disk, not all of them
    assert proc.returncode == 130, err
    assert "interrupted" in err and "resumes" in err
    on_disk = read_rows(results)
    assert 1 <= len(on_disk) < 6
    # WHEN the same command runs again THEN it flies only the missing flights
    rerun = _campaign_cli(campaign_path, tmp_path)
    _, err = rerun.communicate(timeout=180)
    assert rerun.returncode == 0, err
    assert f"resuming: {len(on_disk)} on disk, {6 - len(on_disk)} to fly" in err
    final = read_rows(results)
    assert all(final[k]["wall_s"] == on_disk[k]["wall_s"] for k in on_disk)  # not re-flown
    # AND the final table equals an uninterrupted run's
    assert without_wall(final) == without_wall(local_run[2])


def test_a_worst_flight_s_mission_file_re_flies_it_alone(local_run, campaign, tmp_path):
    from missions.campaign_report import write_report
    from missions.mission_file import load_mission
    from missions.runner import RunOptions, run_mission

    out, run, rows = local_run
    # GIVEN the report of the campaign
    report = write_report(campaign, out, run)
    assert {law: e["flights"] for law, e in report["laws"].items()} == {"paper": 3, "px4": 3}
    worst = report["worst"]["px4"][0]
    assert worst["command"].startswith(f"quadhil run {worst['mission_file']} --out ")
    for name in ("cdf_max_err_deg.png", "cdf_rise_time_s.png", "sensitivity.png"):
        assert (out / "plots" / name).stat().st_size > 1000
    # WHEN its mission file is flown alone as `quadhil run` flies it
    mission = load_mission(worst["mission_file"])
    result = run_mission(mission, RunOptions(out_dir=tmp_path, progress=None, plots=False))
    # THEN the figures are the campaign row's, exactly
    row = rows[worst["flight"]]
    assert flight_figures(result, mission) == {k: row[k] for k in flight_figures(result, mission)}


def test_a_flight_whose_first_alarm_is_swallowed_is_still_timed_out(campaign, monkeypatch):
    # GIVEN a flight that swallows the first wall-time alarm (as Python does with an
    # exception raised in a __del__), then flies on for 3 s
    import contextlib
    import time

    from missions import runner
    from missions.campaign_engine import FlightTimeout

    def swallowing_run(mission, options):
        with contextlib.suppress(FlightTimeout):  # the 0.2 s alarm lands here, and is lost
            time.sleep(1.0)
        time.sleep(3.0)
        raise AssertionError("the flight ran on past its repeated alarms")

    monkeypatch.setattr(runner, "run_mission", swallowing_run)
    # WHEN its limit is 0.2 s  THEN a later alarm ends it: timed out, not failed or ok
    row = fly_flight(campaign.flight(1), timeout_s=0.2)
    assert row["status"] == "timed out", row


def test_a_flight_over_its_wall_time_limit_is_a_timed_out_row(campaign):
    import plant.process.simulator_link  # noqa: F401  (imported before the clock starts)

    # GIVEN a 1.3 s flight WHEN its wall-time limit is 0.2 s
    row = fly_flight(campaign.flight(1), timeout_s=0.2)
    # THEN a row that says so, with the flight's parameters and no figures
    assert row["status"] == "timed out" and "0.2 s" in row["message"]
    assert row["mass_kg"] == campaign.flight(1).values["mass_kg"] and "rms_err_deg" not in row
    assert 0.2 <= row["wall_s"] < 5.0

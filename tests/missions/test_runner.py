"""The runner end to end: vehicle and plant processes, MAVSDK, outputs, repeatability, kills."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bad_missions import BAD
from mission_helpers import child_pids

from hil_bridge.ticklog import read_ticklog
from missions.mission_file import parse_mission
from missions.runner import RunOptions, run_mission
from missions.telemetry import TELEMETRY_COLUMNS

ROOT = Path(__file__).resolve().parents[2]

SHORT = """
[mission]
name = "short"
duration_s = 3.0
seed = 5
link = "udp"

[controller]
att_kq = 280.0

[[event]]
t_s = 0.5
action = "roll_pulses"
amplitude_deg = 15.0
width_s = 0.3
count = 2
gap_s = 0.4

[[event]]
t_s = 1.8
action = "attach_payload"
mass_kg = 0.05
position_m = [0.1, 0.1, 0.0]

[[event]]
t_s = 2.0
action = "adaptation"
enabled = true
"""


def _run(tmp_path: Path, name: str, text: str = SHORT, **options):
    mission = parse_mission(text, source=f"{name}.toml")
    return run_mission(
        mission, RunOptions(out_dir=tmp_path / name, progress=None, gcs_url=None, **options)
    )


@pytest.fixture(scope="module")
def udp_run(tmp_path_factory):
    """The short mission flown once over UDP, shared by the tests that read it."""
    return _run(tmp_path_factory.mktemp("udp"), "udp")


def test_a_udp_run_writes_every_output_of_design_7(udp_run):
    # GIVEN a short mission WHEN the runner flies it over UDP with both processes
    result = udp_run
    out = result.out_dir
    # THEN telemetry.csv has the listed columns, one row per tick of the 3 s flight
    header = (out / "telemetry.csv").read_text().splitlines()[0].split(",")
    assert header == list(TELEMETRY_COLUMNS)
    assert result.metrics["ticks"] == 3000
    # AND metrics.json, the plots, the mission as run and a tlog pymavlink reads
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["real_time_factor"] > 0 and len(metrics["steps"]) == 4
    assert metrics["link_counters"]["plant"]["missing_replies"] == 0
    assert {p.name for p in result.plots} >= {
        "attitude.png",
        "roll_closeup.png",
        "adaptive_estimates.png",
    }
    again = parse_mission((out / "mission.toml").read_text())
    assert again.controller["ATT_KQ"] == 280.0
    assert _tlog_count(out / "flight.tlog", "HIL_SENSOR") >= 3000


def _tlog_count(path: Path, msg_type: str) -> int:
    from pymavlink import mavutil

    mlog = mavutil.mavlink_connection(str(path), dialect="common")
    n = 0
    while True:
        m = mlog.recv_match(blocking=False)
        if m is None:
            return n
        n += m.get_type() == msg_type


def test_the_same_lockstep_mission_twice_over_udp_gives_identical_telemetry(tmp_path, udp_run):
    # GIVEN one mission and seed WHEN flown a second time over UDP (two new processes)
    again = _run(tmp_path, "again")
    # THEN the telemetry files are byte-identical
    assert (again.out_dir / "telemetry.csv").read_bytes() == (
        udp_run.out_dir / "telemetry.csv"
    ).read_bytes()


@pytest.mark.parametrize("link", ["tcp", "serial"])
def test_tcp_and_serial_runs_fly_the_same_flight_as_udp(tmp_path, udp_run, link):
    # GIVEN the same mission over TCP, or over serial (a pseudo-terminal pair), THEN the flight
    # is the UDP flight bit for bit: lockstep makes the transport irrelevant
    other = _run(tmp_path, link, link=link)
    assert (other.out_dir / "telemetry.csv").read_bytes() == (
        udp_run.out_dir / "telemetry.csv"
    ).read_bytes()


@pytest.fixture(scope="module")
def mem_run(tmp_path_factory):
    """The short mission flown once over the in-memory link, every log also as CSV."""
    return _run(tmp_path_factory.mktemp("mem"), "memory", link="memory", logs="all")


def test_the_memory_link_flies_the_same_flight_as_udp(mem_run, udp_run):
    # GIVEN the in-memory link (one process, no MAVSDK: parameters and events set directly)
    # THEN the same flight as over UDP, where they travelled as PARAM_SET and mission items
    assert (mem_run.out_dir / "telemetry.csv").read_bytes() == (
        udp_run.out_dir / "telemetry.csv"
    ).read_bytes()


def test_the_binary_and_the_text_logs_hold_the_same_numbers(mem_run, udp_run):
    # GIVEN a run with the default logs (UDP) and one with --logs all (memory)
    # THEN by default the processes' logs are Parquet only; with "all" their CSVs are there
    # too, and every CSV holds exactly the numbers of its Parquet twin
    assert {"plant.parquet", "vehicle.parquet", "telemetry.parquet"} <= {
        p.name for p in udp_run.out_dir.iterdir()
    }
    assert not (udp_run.out_dir / "plant.csv").exists()
    assert not (udp_run.out_dir / "vehicle.csv").exists()
    for name in ("plant", "vehicle", "telemetry"):
        text = read_ticklog(mem_run.out_dir / f"{name}.csv")
        binary = read_ticklog(mem_run.out_dir / f"{name}.parquet")
        assert text[0] == binary[0], name
        assert len(binary[1]) >= 3000 and np.array_equal(text[1], binary[1], equal_nan=True)


def _wait_for_tlog(runner: subprocess.Popen, tlog: Path, size: int) -> None:
    """Until the running flight's tlog holds ``size`` bytes (60 s at most)."""
    deadline = time.monotonic() + 60
    while not (tlog.exists() and tlog.stat().st_size > size):
        assert runner.poll() is None, "the runner ended before the flight was under way"
        assert time.monotonic() < deadline, "no tlog growing within 60 s"
        time.sleep(0.05)


def test_a_run_killed_with_sigkill_leaves_a_readable_tlog_and_no_processes(tmp_path):
    # GIVEN a 30 s mission flown by `quadhil run` over UDP
    mission = tmp_path / "long.toml"
    mission.write_text(SHORT.replace("duration_s = 3.0", "duration_s = 30.0"))
    out = tmp_path / "killed"
    runner = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "missions.cli",
            "run",
            str(mission),
            "--out",
            str(out),
            "--quiet",
            "--gcs",
            "",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    tlog = out / "flight.tlog"
    try:
        _wait_for_tlog(runner, tlog, 200_000)
        children = child_pids(runner.pid)
        assert children, "the runner has no plant / vehicle processes"
        # WHEN the runner is killed with SIGKILL part-way
        runner.send_signal(signal.SIGKILL)
        runner.wait(10)
        # THEN its plant and vehicle die with it
        deadline = time.monotonic() + 10
        while any(
            Path(f"/proc/{c}").exists()
            and "Z" not in Path(f"/proc/{c}/stat").read_text().split()[2]
            for c in children
        ):
            assert time.monotonic() < deadline, "plant / vehicle survived the runner"
            time.sleep(0.05)
    finally:
        if runner.poll() is None:
            runner.kill()
    # AND pymavlink reads the tlog up to its last full frame
    n = _tlog_count(tlog, "HIL_SENSOR")
    assert n > 1000
    size = tlog.stat().st_size
    assert size > 0 and os.path.getsize(tlog) == size


def test_an_invalid_mission_fails_before_any_process_starts(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[mission]\nduration_s = 5.0\nlink = "pigeon"\n')
    out = tmp_path / "never"
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "missions.cli", "run", str(bad), "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert "bad.toml" in proc.stderr and "link" in proc.stderr and "'pigeon'" in proc.stderr
    assert not out.exists(), "outputs were started for an invalid mission"
    assert time.monotonic() - t0 < 20


@pytest.mark.parametrize("kind", sorted(BAD))
def test_quadhil_run_refuses_each_kind_of_invalid_mission(tmp_path, capsys, kind):
    from missions.cli import main

    text, words = BAD[kind]
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    out = tmp_path / "never"
    # WHEN `quadhil run bad.toml --out DIR` THEN exit 2 naming the mistake, and nothing started
    assert main(["run", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err
    for word in words:
        assert word in err, f"{kind}: {word!r} not in {err!r}"
    assert not out.exists()


def test_quadhil_plot_draws_a_run_folders_figures_on_demand(mem_run, tmp_path):
    # GIVEN a folder holding only a run's telemetry and its mission as run
    import shutil

    from missions.cli import main as cli

    for name in ("telemetry.parquet", "mission.toml"):
        shutil.copy(mem_run.out_dir / name, tmp_path / name)
    # WHEN `quadhil plot DIR` draws it
    assert cli(["plot", str(tmp_path)]) == 0
    # THEN the same figures as the run's (drawn by its plot workers beside the metrics), PNGs
    drawn = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert drawn == sorted(p.name for p in mem_run.plots) and len(drawn) == 5
    for p in mem_run.plots:
        assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_quadhil_plot_of_a_folder_without_telemetry_says_so(tmp_path, capsys):
    # GIVEN a folder with a mission but no telemetry  WHEN plotted  THEN exit 2, naming it
    from missions.cli import main as cli

    (tmp_path / "mission.toml").write_text(SHORT)
    assert cli(["plot", str(tmp_path)]) == 2
    assert "telemetry.parquet" in capsys.readouterr().err


def test_a_run_stopped_with_sigterm_writes_its_outputs_with_status_aborted(tmp_path):
    # GIVEN a 60 s mission flown by `quadhil run` over UDP
    mission = tmp_path / "long.toml"
    mission.write_text(SHORT.replace("duration_s = 3.0", "duration_s = 60.0"))
    out = tmp_path / "stopped"
    runner = subprocess.Popen(
        [sys.executable, "-m", "missions.cli", "run", str(mission), "--out", str(out),
         "--quiet", "--gcs", "", "--no-plots"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    try:
        _wait_for_tlog(runner, out / "flight.tlog", 50_000)
        # WHEN the runner gets SIGTERM part-way (as a batch system stops a job)
        runner.send_signal(signal.SIGTERM)
        _, err = runner.communicate(timeout=60)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait(10)
    # THEN it exits 1 having written telemetry.csv and metrics.json from the tick logs the
    # plant and the vehicle left, with status aborted, and says so last
    assert runner.returncode == 1, err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "aborted" and "interrupted" in metrics["verdict"]["reason"]
    assert 100 < metrics["ticks"] < 60_000
    rows = (out / "telemetry.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,") and len(rows) == metrics["ticks"] + 1
    assert "aborted" in err.strip().splitlines()[-1]

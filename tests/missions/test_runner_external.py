"""The runner with a plant or a vehicle that it did not start (`--plant URL`, `--vehicle URL`)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil_bridge.ticklog import read_ticklog
from missions.mission_file import parse_mission
from missions.processes import free_port
from missions.runner import RunOptions, run_mission

ROOT = Path(__file__).resolve().parents[2]

MISSION = """
[mission]
name = "external"
duration_s = 3.0
seed = 21
link = "tcp"

[[event]]
t_s = 0.5
action = "roll_pulses"
amplitude_deg = 15.0
width_s = 0.3
count = 2
gap_s = 0.4

[[event]]
t_s = 2.0
action = "adaptation"
enabled = true
"""


def _start(*argv: str, log: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [sys.executable, "-m", "missions.cli", *argv],
        cwd=ROOT,
        env=env,
        stdout=open(log, "w"),
        stderr=subprocess.STDOUT,
    )


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def _columns(path: Path, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    header, data = read_ticklog(path)
    idx = {c: i for i, c in enumerate(header)}
    return data[:, idx["t_us"]], data[:, [idx[n] for n in names]]


def test_flying_a_running_plant_logs_the_plant_as_the_vehicle_sees_it(tmp_path):
    # GIVEN a plant started by hand (with its own truth log), serving TCP
    mission_file = tmp_path / "m.toml"
    mission_file.write_text(MISSION)
    port = free_port(socket.SOCK_STREAM)
    plant = _start(
        "plant",
        "--hil",
        f"tcpin:127.0.0.1:{port}",
        "--mission",
        str(mission_file),
        "--log",
        str(tmp_path / "own_plant.csv"),
        "--quiet",
        log=tmp_path / "plant.out",
    )
    try:
        # WHEN the runner flies it with `--plant tcp:...` (it starts only the vehicle)
        result = run_mission(
            parse_mission(MISSION, source="m.toml"),
            RunOptions(
                out_dir=tmp_path / "run",
                progress=None,
                gcs_url=None,
                plant_url=f"tcp:127.0.0.1:{port}",
            ),
        )
        plant.wait(30)
    finally:
        _stop(plant)
    # THEN the whole flight is there, with metrics, and the truth the vehicle logged from
    # HIL_STATE_QUATERNION (asked for at the tick rate, held between frames) equals the
    # plant's own to float32 precision on practically every tick, and is at most a tick old
    assert result.metrics["ticks"] == 3000 and len(result.metrics["steps"]) == 4
    names = ["true_qw", "true_qx", "true_qy", "true_qz", "true_p_rad_s"]
    t_obs, obs = _columns(tmp_path / "run" / "plant.csv", names)
    t_own, own = _columns(tmp_path / "own_plant.csv", names)
    common, io, iw = np.intersect1d(t_obs, t_own, return_indices=True)
    assert len(common) >= 3000
    diff = np.abs(obs[io] - own[iw])
    exact = np.all(diff < 1e-6, axis=1)
    assert exact.mean() > 0.995
    assert np.nanmax(diff[:, :4]) < 1e-4 and np.nanmax(diff[:, 4]) < 0.05


def _ticks_behind(got: np.ndarray, want: np.ndarray, most: int) -> np.ndarray:
    """Per tick, how many ticks back ``want`` held the value ``got`` shows (float32
    precision), the fewest; -1 where none of the last ``most`` ticks did."""
    lag = np.full(len(got), -1)
    for d in range(most, -1, -1):
        past = np.full(len(got), np.nan)
        past[d:] = want[: len(want) - d]
        lag[np.abs(got - past) < 1e-6] = d
    return lag


def test_flying_a_running_vehicle_rebuilds_its_side_from_its_telemetry(tmp_path):
    # GIVEN a vehicle started by hand (its own log as the reference), dialing a plant's port
    hil = free_port(socket.SOCK_STREAM)
    api = free_port()
    vehicle = _start(
        "vehicle",
        "--hil",
        f"tcp:127.0.0.1:{hil}",
        "--api",
        f"udpout:127.0.0.1:{api}",
        "--log",
        str(tmp_path / "own_vehicle.csv"),
        log=tmp_path / "vehicle.out",
    )
    try:
        # WHEN the runner flies the mission in real time with `--vehicle udpin://...`
        result = run_mission(
            parse_mission(MISSION, source="m.toml"),
            RunOptions(
                out_dir=tmp_path / "run",
                progress=None,
                gcs_url=None,
                vehicle_url=f"udpin://127.0.0.1:{api}",
                hil_url=f"tcpin:127.0.0.1:{hil}",
                realtime=True,
            ),
        )
    finally:
        _stop(vehicle)
    assert result.metrics["ticks"] >= 2990
    # THEN the reference rebuilt from the mission equals the vehicle's own, tick for tick,
    # and the streamed estimate and command are held copies of the vehicle's own values
    names = ["mission_t_us", "ref_qx", "cmd_qx", "est_qx"]
    t_rec, rec = _columns(tmp_path / "run" / "vehicle.csv", names)
    t_own, own = _columns(tmp_path / "own_vehicle.csv", names)
    _common, ir, io = np.intersect1d(t_rec, t_own, return_indices=True)
    flying = own[io, 0] >= 0
    assert np.array_equal(rec[ir][flying, 0], own[io][flying, 0])  # same mission time
    assert np.max(np.abs(rec[ir][flying, 1] - own[io][flying, 1])) < 1e-6
    for k in (2, 3):  # q_c, estimate: held from the first streamed sample on
        behind = _ticks_behind(rec[ir][:, k], own[io][:, k], 50)[flying]
        held = ~np.isnan(rec[ir][flying, k])
        assert held.mean() > 0.99
        # every held value is one the vehicle had (float32), never a later one, at most 50
        # ticks before (from the 50th flying tick on: an earlier one may hold a sample from
        # before the flight, which the vehicle's own log leaves NaN); within the stream's
        # period (4 ticks at 250 Hz) on most ticks (a loaded host delays or drops samples)
        assert np.all(behind[50:][held[50:]] >= 0)
        assert (behind[held] <= 4).mean() > 0.9


@pytest.mark.parametrize("link", ["udp", "tcp"])
def test_the_plant_port_for_a_running_vehicle_follows_px4s_convention(link):
    from missions.run_processes import external_vehicle_hil

    mission = parse_mission(MISSION.replace('link = "tcp"', f'link = "{link}"'))
    url = external_vehicle_hil(mission, RunOptions(out_dir=Path("x"), vehicle_url="u"))
    assert url == {"tcp": "tcpin:127.0.0.1:4560", "udp": "udpin:127.0.0.1:14560"}[link]


def test_a_plant_url_with_nothing_there_fails_at_once_naming_it(tmp_path):
    # GIVEN `--plant tcp:...` on a port where no plant listens
    from missions.run_processes import PLANT_ABSENT_S
    from missions.runner import RunError

    url = f"tcp:127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    options = RunOptions(out_dir=tmp_path / "run", progress=None, gcs_url=None, plant_url=url)
    # WHEN the runner flies THEN it fails once the vehicle has had no sensor data for 2 s
    # (not after 120 s + 20 s per mission second), naming the URL
    with pytest.raises(RunError, match=f"no plant at {url}: the vehicle got no HIL_SENSOR"):
        run_mission(parse_mission(MISSION, source="m.toml"), options)
    assert PLANT_ABSENT_S == 2.0

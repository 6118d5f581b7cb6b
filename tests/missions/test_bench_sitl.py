"""The SITL bench's plumbing (not its speed): the two-process flight and what it reports."""

from __future__ import annotations

import json
import os

from mission_helpers import child_pids

from missions import bench_sitl


def test_two_process_flight_reports_each_processs_own_peak_memory(tmp_path):
    # GIVEN a 1 s lockstep mission of the bench
    mission = tmp_path / "m.toml"
    mission.write_text(bench_sitl._mission_text(1.0))
    before = child_pids(os.getpid())
    # WHEN plant and vehicle fly it as two processes over UDP
    s = bench_sitl._fly_two_processes(mission, tmp_path, False, 120.0)
    # THEN the flight ran to its end, both wrote their logs, each reported its own peak
    # memory (from its summary, not the wait status), and neither process is left
    assert s["ended"] == "duration" and s["flight_ticks"] == 1000
    for log in ("plant.parquet", "vehicle.parquet", "flight.tlog"):
        assert (tmp_path / log).stat().st_size > 0, log
    vehicle = json.loads((tmp_path / "vehicle_summary.json").read_text())
    assert s["vehicle_rss_mb"] == vehicle["peak_rss_mb"]
    assert s["plant_rss_mb"] == s["peak_rss_mb"]
    assert 10.0 < s["vehicle_rss_mb"] < 300.0 and 10.0 < s["plant_rss_mb"] < 300.0
    assert child_pids(os.getpid()) <= before

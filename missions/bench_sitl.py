"""The whole loop's speed: full SITL over UDP against a bare ping-pong, the same
flight in memory, real-time pacing, and the memory of each process.

* ``sitl_udp_us`` / ``sitl_udp_rtf``: the plant and the vehicle as two processes, lockstep at
  1 kHz over UDP, the complete controller (filter, generator, baseline + MRAC, allocation, PCH,
  height hold, sequencer) flying roll pulses for ``flight_s``; µs per tick from the plant's own
  wall clock (boot excluded). ``sitl_udp_ratio`` divides it by ``pingpong_udp_two_cpu_us``,
  a bare UDP ping-pong of the same frame sizes (74 bytes down, 93 up) between two processes,
  measured in this run and placed as the SITL pair runs: one process on each CPU (the two
  SITL processes spin in lockstep, so each holds a CPU of its own). Its ends sleep in every
  read, so each round trip pays two cross-CPU wake-ups, which the SITL processes avoid by
  spinning (``--spin-us``). ``pingpong_udp_unpinned_us`` is the same ping-pong placed by the
  OS scheduler (``sitl_udp_unpinned_ratio``): it swings from 38 to 124 µs with the placement
  (same CPU or not), which is why it is not the headline reference. ``pingpong_udp_spin_us``
  is the ping-pong with both ends spinning as the SITL does (the transport's floor for it)
  and ``sitl_udp_spin_ratio`` the SITL against that.
* ``sitl_memory_rtf``: the same flight, plant and flight core in this process over the
  in-memory link (the same MAVLink bytes).
* ``realtime_*``: the plant pacing itself on the wall clock at 1 kHz for ``realtime_s``
  against the vehicle process: share of ticks whose reply came before the next tick was due,
  round-trip latency p50 / p99 / max.
* ``peak_rss_*_mb``: peak resident memory of the plant and vehicle processes of the SITL
  flight, as each reports it in its ``--summary-json`` at exit (``VmHWM``, logs written;
  ``hil_bridge.peak_rss``); ``peak_rss_mb`` is the larger. (``wait4``'s ``ru_maxrss`` of a
  child is no measure here: Linux reports the parent's peak when that is larger, which made
  both processes read this benchmark's own 96 MB.)

Both processes write the logs a run writes (``plant.parquet``, ``flight.tlog``,
``vehicle.parquet``) and spin in lockstep as by default (``--spin-us``); the vehicle has no
ground link (``--api none``: no ground station takes part; ``controller_ground_link_*`` time its
service).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from missions.processes import free_port


def _mission_text(flight_s: float, *, realtime: bool = False) -> str:
    events = []
    t = 1.0
    while t + 1.5 < flight_s:
        events.append(
            f'[[event]]\nt_s = {t}\naction = "roll_pulses"\namplitude_deg = 20.0\n'
            "width_s = 0.35\ncount = 2\ngap_s = 0.35\nalternate = true\n"
        )
        t += 3.0
    return (
        f'[mission]\nname = "bench"\nduration_s = {flight_s}\nseed = 9\n'
        f'mode = "{"realtime" if realtime else "lockstep"}"\nlink = "udp"\n\n'
        '[[event]]\nt_s = 0.5\naction = "adaptation"\nenabled = true\n\n' + "\n".join(events)
    )


def _wait_child(proc: subprocess.Popen, timeout_s: float) -> int:
    """Wait for a child; its exit status (killed and an error after ``timeout_s``)."""
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise RuntimeError(f"bench: {proc.args[3]} did not finish within {timeout_s:g} s") from None


def _fly_two_processes(mission_path: Path, folder: Path, realtime: bool, timeout_s: float) -> dict:
    port = free_port()
    cli = [sys.executable, "-m", "missions.cli"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    vehicle = subprocess.Popen(
        [
            *cli,
            "vehicle",
            "--hil",
            f"udpout:127.0.0.1:{port}",
            "--mission",
            str(mission_path),
            "--arm",
            "--api",
            "none",
            "--max-wall-s",
            str(timeout_s),
            "--log",
            str(folder / "vehicle.parquet"),
            "--summary-json",
            str(folder / "vehicle_summary.json"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=open(folder / "vehicle.log", "w"),  # noqa: SIM115
        env=env,
    )
    plant = None
    try:
        argv = [
            *cli,
            "plant",
            "--hil",
            f"udpin:127.0.0.1:{port}",
            "--mission",
            str(mission_path),
            "--quiet",
            "--summary-json",
            str(folder / "summary.json"),
            "--log",
            str(folder / "plant.parquet"),
            "--tlog",
            str(folder / "flight.tlog"),
        ]
        if realtime:
            argv += ["--mode", "realtime"]
        plant = subprocess.Popen(
            argv,
            stdout=subprocess.DEVNULL,
            stderr=open(folder / "plant.log", "w"),  # noqa: SIM115
            env=env,
        )
        rc = _wait_child(plant, timeout_s)
        if rc != 0:
            raise RuntimeError(
                f"bench: the plant exited with {rc}: {(folder / 'plant.log').read_text()[-800:]}"
            )
        vehicle.send_signal(signal.SIGTERM)
        rc = _wait_child(vehicle, 10.0)
        if rc != 0:
            raise RuntimeError(
                f"bench: the vehicle exited with {rc}: "
                f"{(folder / 'vehicle.log').read_text()[-800:]}"
            )
    finally:
        for p in (plant, vehicle):
            if p is not None and p.returncode is None:
                p.kill()
                p.wait()
    summary = json.loads((folder / "summary.json").read_text())
    vehicle_summary = json.loads((folder / "vehicle_summary.json").read_text())
    summary["plant_rss_mb"] = summary["peak_rss_mb"]
    summary["vehicle_rss_mb"] = vehicle_summary["peak_rss_mb"]
    return summary


def _fly_memory(text: str) -> float:
    """The runner's in-memory flight of the mission (its logs written); real-time factor."""
    from missions.mission_file import parse_mission
    from missions.runner import RunOptions, _fly_in_memory

    mission = parse_mission(text, source="bench.toml")
    with tempfile.TemporaryDirectory() as tmp:
        flown = _fly_in_memory(mission, Path(tmp), RunOptions(out_dir=Path(tmp), progress=None))
    return flown["real_time_factor"]


def run(quick: bool = False) -> dict[str, float]:
    from hil_bridge.bench import pingpong_figures, two_process_figures, usable_cpus
    from hil_bridge.sockets import LOCKSTEP_SPIN_S

    flight_s = 10.0 if quick else 60.0
    realtime_s = 5.0 if quick else 20.0
    figures: dict[str, float] = {}
    ticks, rounds = (2000, 3) if quick else (5000, 5)
    cpus = usable_cpus()
    two_cpus = (cpus[0], cpus[1]) if len(cpus) >= 2 else (None, None)
    pp = two_process_figures("udp", ticks, rounds, two_cpus)
    figures["pingpong_udp_two_cpu_us"] = pp["pingpong_udp_us"]
    pp = two_process_figures("udp", ticks, rounds, (None, None))
    figures["pingpong_udp_unpinned_us"] = pp["pingpong_udp_us"]
    figures["pingpong_udp_spin_us"] = pingpong_figures("udp", ticks, rounds, LOCKSTEP_SPIN_S)
    with tempfile.TemporaryDirectory(prefix="quadhil-bench-") as tmp:
        folder = Path(tmp)
        lockstep = folder / "lockstep.toml"
        lockstep.write_text(_mission_text(flight_s))
        s = _fly_two_processes(lockstep, folder, False, 60.0 + 10.0 * flight_s)
        tick_us = s["wall_time_s"] / s["ticks"] * 1e6
        figures["sitl_udp_us"] = tick_us
        figures["sitl_udp_rtf"] = s["real_time_factor"]
        figures["sitl_udp_ratio"] = tick_us / figures["pingpong_udp_two_cpu_us"]
        figures["sitl_udp_unpinned_ratio"] = tick_us / figures["pingpong_udp_unpinned_us"]
        figures["sitl_udp_spin_ratio"] = tick_us / figures["pingpong_udp_spin_us"]
        figures["sitl_udp_rtt_p50_us"] = s["counters"]["latency_p50_us"]
        figures["sitl_udp_rtt_p99_us"] = s["counters"]["latency_p99_us"]
        figures["peak_rss_plant_mb"] = s["plant_rss_mb"]
        figures["peak_rss_vehicle_mb"] = s["vehicle_rss_mb"]
        figures["peak_rss_mb"] = max(s["plant_rss_mb"], s["vehicle_rss_mb"])
        figures["sitl_memory_rtf"] = _fly_memory(_mission_text(flight_s))

        rt = folder / "realtime.toml"
        rt.write_text(_mission_text(realtime_s, realtime=True))
        r = _fly_two_processes(rt, folder, True, 60.0 + 3.0 * realtime_s)
        c = r["counters"]
        ticks = max(1, c["ticks_sent"])
        on_time = ticks - c["late_replies"] - c["missing_replies"]
        figures["realtime_ticks"] = float(ticks)
        figures["realtime_on_time_pct"] = 100.0 * on_time / ticks
        figures["realtime_late_ticks"] = float(c["late_replies"])
        figures["realtime_missing_ticks"] = float(c["missing_replies"])
        figures["realtime_p50_ms"] = c["latency_p50_us"] / 1000.0
        figures["realtime_p99_ms"] = c["latency_p99_us"] / 1000.0
        figures["realtime_max_ms"] = c["latency_max_us"] / 1000.0
        if r.get("realtime"):
            figures["realtime_pacer_late_ticks"] = float(r["realtime"]["late_ticks"])
            figures["realtime_wake_error_p99_us"] = float(r["realtime"]["wake_error_p99_us"])
    return figures


if __name__ == "__main__":
    for key, value in run(quick="--quick" in sys.argv).items():
        print(f"{key:<28} {value:10.3f}")

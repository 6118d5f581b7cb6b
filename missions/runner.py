"""The mission runner: fly one mission and turn it into DESIGN §7's outputs.

Over a network or serial link the runner starts the vehicle process, drives it through MAVSDK
(connect, set the ``[controller]`` parameters, upload the controller events as mission items,
arm, start the mission), then starts the plant process, which flies the mission's duration in
lockstep (or real time) and exits. Arming before the plant's first sensor frame makes the
first tick the flight start on both ends (docs/architecture.md §3), so a lockstep run repeats
bit for bit. Over the in-memory link plant and flight core run in this process, through the
same MAVLink bytes.

Afterwards: ``telemetry.parquet`` and ``telemetry.csv`` (the two tick logs joined),
``metrics.json``, ``plots/*.png``, ``mission.toml`` (as run). Our plant and vehicle keep their
own tick logs as ``plant.parquet`` and ``vehicle.parquet`` (``RunOptions.logs`` "all": also as
``plant.csv`` and ``vehicle.csv``); ``flight.tlog`` (the HIL link) is written by the plant as
it goes, ``ground.tlog`` (the vehicle's ground links, process runs) by the vehicle, both stamped
with the simulation time; the processes' own output goes to ``plant.log`` and ``vehicle.log``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from missions.mission_file import Mission
from missions.run_options import (
    LOG_CHOICES,
    FlightAborted,
    RunError,
    RunOptions,
    RunResult,
    say,
)
from missions.run_outputs import outputs
from missions.run_processes import firmware_finish, fly_processes


def run_mission(mission: Mission, options: RunOptions) -> RunResult:
    """Fly ``mission`` as ``options`` say. A flight that went wrong still returns its outputs,
    judged in ``RunResult.verdict`` (lost control, link lost, aborted: cut short by a signal,
    a dead process, a timeout; built from whatever tick logs exist); ``RunError`` with the
    reason when nothing could be flown or no tick log exists."""
    # overrides are validated as in a file (a link the mode cannot use is caught here)
    if options.link:
        mission = mission.with_overrides(link=options.link)
    if options.realtime:
        mission = mission.with_overrides(mode="realtime")
    out = Path(options.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "mission.toml").write_text(mission.to_toml(), encoding="utf-8")
    firmware = options.vehicle_program == "firmware"
    if firmware and (mission.link == "memory" or options.plant_url or options.vehicle_url):
        raise RunError(
            "--vehicle-program firmware flies over --link serial or udp with a plant this "
            "runner starts (no --plant / --vehicle)"
        )
    if options.logs not in LOG_CHOICES:
        raise RunError(f"logs {options.logs!r}; allowed: {', '.join(LOG_CHOICES)}")
    if options.signing_key and (firmware or options.autopilot != "none"
                                or options.vehicle_program == "firmware-qemu"):
        raise RunError("--signing-key: only our own vehicle (--vehicle-program python) signs "
                       "the HIL link")
    if options.signing_key:
        from hil_bridge.signing import load_key

        try:
            load_key(options.signing_key)
        except ValueError as exc:
            raise RunError(f"--signing-key: {exc}") from None
    # the plot workers import matplotlib while the flight flies (missions.plot_process)
    plotter = _plot_workers(options)
    try:
        return _fly_and_outputs(mission, out, options, plotter)
    finally:
        if plotter is not None:
            plotter.close()


def _plot_workers(options: RunOptions) -> Any:
    if not options.plots:
        return None
    from missions.plot_process import PlotWorkers

    return PlotWorkers(options.python)


def _fly_and_outputs(mission: Mission, out: Path, options: RunOptions, plotter: Any) -> RunResult:
    t0 = time.perf_counter()
    firmware = options.vehicle_program == "firmware"
    aborted = None
    try:
        if options.autopilot != "none":
            if options.autopilot not in AUTOPILOTS:
                raise RunError(
                    f"autopilot {options.autopilot!r}; allowed: none, {', '.join(AUTOPILOTS)}"
                )
            extra = AUTOPILOTS[options.autopilot](mission, out, options)
        elif mission.link == "memory":
            extra = _fly_in_memory(mission, out, options)
        else:
            extra = fly_processes(mission, out, options)
    except FlightAborted as exc:
        extra, aborted = exc.extra, exc.reason
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM through run_cli: the processes were stopped
        extra, aborted = {}, "interrupted"
    if firmware:
        firmware_finish(mission, out, extra, aborted)
    wall_s = time.perf_counter() - t0
    return outputs(mission, out, extra, wall_s, options, aborted, plotter)


def _fly_ardupilot(mission: Mission, out: Path, options: RunOptions) -> dict[str, Any]:
    from missions.ardupilot_flight import FlightError, fly_ardupilot
    from missions.ardupilot_sitl import SitlError
    from plant.process.plant_run import PlantRunError

    try:
        return fly_ardupilot(mission, out, options.ardupilot_build, options.progress)
    except (SitlError, FlightError, PlantRunError) as exc:
        raise RunError(str(exc)) from None


def _fly_px4(mission: Mission, out: Path, options: RunOptions) -> dict[str, Any]:
    from missions.px4_run import fly_px4

    return fly_px4(mission, out, options)


# A real autopilot on our plant: name -> function(mission, out_dir, options) -> the run's extra
# metrics; it writes plant.csv and vehicle.csv (its side of the flight), from which the usual
# outputs follow.
AUTOPILOTS: dict[str, Callable[[Mission, Path, RunOptions], dict[str, Any]]] = {
    "px4": _fly_px4,
    "ardupilot": _fly_ardupilot,
}
AUTOPILOT_CHOICES = ("none", *AUTOPILOTS)


# -- in memory ----------------------------------------------------------------------------
def _fly_in_memory(mission: Mission, out: Path, options: RunOptions) -> dict[str, Any]:
    from controller.core.flight_core import FlightCore
    from controller.core.vehicle_log import VEHICLE_LOG_COLUMNS
    from hil_bridge.ticklog import TickLog
    from plant.process.memory_flight import run_memory

    core = FlightCore(mission.vehicle_setup())
    result = core.arm()
    if not result.accepted:
        raise RunError(f"{mission.name}: the flight core refused to arm: {result.reason}")
    vlog = TickLog(out / "vehicle.parquet", VEHICLE_LOG_COLUMNS)
    tick, append = core.tick, vlog.append
    n = 0
    t_last = time.perf_counter()

    def answer(sensor, truth, gps):
        nonlocal n, t_last
        act = tick(sensor, truth, gps, append)
        n += 1
        if not n % 2000:
            now = time.perf_counter()
            say(
                options,
                f"run: {mission.name}: t = {n / mission.rate_hz:6.2f} s "
                f"({2000 / mission.rate_hz / (now - t_last):5.1f}x real time)",
            )
            t_last = now
        return act

    say(options, f"run: {mission.name}: in memory, lockstep, {mission.duration_s} s")
    t0 = time.perf_counter()
    try:
        res = run_memory(
            mission.plant_setup(),
            answer,
            log_path=out / "plant.parquet",
            tlog_path=out / "flight.tlog",
            signing=options.signing_key,
        )
    except Exception as exc:
        raise FlightAborted(f"in-memory flight failed: {exc}") from exc
    finally:
        vlog.close()
    return {
        "link": "memory",
        "mode": "lockstep",
        "plant_ticks": res.ticks,
        "flight_wall_s": res.wall_time_s,
        "real_time_factor": res.real_time_factor,
        "run_memory_wall_s": time.perf_counter() - t0,
        "link_counters": {"plant": res.counters.as_dict(),
                          "vehicle": res.vehicle_counters.as_dict()},
    }



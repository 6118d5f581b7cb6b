"""A mission flown by processes (``missions.runner``, links udp, tcp and serial): the plant
process, the vehicle process driven through MAVSDK, or someone else's plant or vehicle in
their place; their HIL URLs, argument lists, end and figures.
"""

from __future__ import annotations

import contextlib
import json
import signal
import socket
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from missions.mission_file import Mission
from missions.processes import Proc, exited, free_port, start_process, stop_process, tail
from missions.run_options import FlightAborted, RunError, RunOptions, say

PLANT_BOOT_TIMEOUT_S = 60.0
_PLANT_PROGRESS = ("plant: mission t", "plant: waiting")  # the plant's progress lines
_WATCH_S = 0.1  # how often the runner looks at its processes during a flight
PLANT_ABSENT_S = 2.0  # --plant URL: the vehicle must get sensor data within this


def _hil_urls(
    mission: Mission, options: RunOptions, stack: contextlib.ExitStack
) -> tuple[str, str]:
    """(plant URL, vehicle URL) of the HIL link."""
    if mission.link == "udp":
        port = free_port(socket.SOCK_DGRAM)
        return f"udpin:127.0.0.1:{port}", f"udpout:127.0.0.1:{port}"
    if mission.link == "tcp":
        port = free_port(socket.SOCK_STREAM)
        return f"tcpin:127.0.0.1:{port}", f"tcp:127.0.0.1:{port}"
    if mission.link == "serial":
        if options.serial_device:
            return f"{options.serial_device},{options.baud}", ""
        from missions.pty_relay import PtyRelay

        relay = stack.enter_context(PtyRelay())
        return f"{relay.device_a},{options.baud}", f"{relay.device_b},{options.baud}"
    raise RunError(f"link {mission.link!r} is not a process link")


def external_vehicle_hil(mission: Mission, options: RunOptions) -> str:
    """The plant's HIL server URL for a vehicle that is not ours."""
    if options.hil_url:
        return options.hil_url
    if mission.link == "serial":
        if not options.serial_device:
            raise RunError("--vehicle over serial needs --serial-device (the board's port)")
        return f"{options.serial_device},{options.baud}"
    return {"tcp": "tcpin:127.0.0.1:4560", "udp": "udpin:127.0.0.1:14560"}[mission.link]


def _vehicle_side_from_stream(mission: Mission, recorder: Any, out: Path,
                              t_start_us: int | None) -> None:
    """The vehicle log rebuilt from its streams; ``t_start_us``: its flight start, the
    ``time_usec`` its first armed reply answered (from the plant's summary)."""
    from missions.vehicle_stream import vehicle_log_from_stream

    recorder.save(out / "vehicle_stream.json")
    try:
        vehicle_log_from_stream(
            out / "plant.csv", out / "vehicle_stream.json", mission, out / "vehicle.csv",
            t_start_us=t_start_us,
        )
    except ValueError as exc:
        raise RunError(f"{mission.name}: {exc}") from None


def _vehicle_model_file(mission: Mission, out: Path) -> Path:
    """The vehicle's own mission file: [mission] and [design] and the law, nothing it must
    receive over MAVLink (parameters and events come from the ground, as on a real vehicle)."""
    text = mission.to_toml()
    keep: list[str] = []
    section = ""
    for line in text.splitlines():
        if line.startswith("["):
            section = line.strip()
        if section == "[[event]]":
            continue
        if section == "[controller]" and line and not line.startswith(("[", "law")):
            continue
        keep.append(line)
    path = out / "vehicle_model.toml"
    path.write_text("\n".join(keep) + "\n", encoding="utf-8")
    return path


def _firmware_argv(
    mission: Mission, options: RunOptions, hil_url: str, api_port: int, out: Path
) -> list[str]:
    from missions import fw_vehicle

    try:
        program = fw_vehicle.build_host()
        ground = f"udpout:127.0.0.1:{api_port}"
        return fw_vehicle.vehicle_argv(program, mission, hil_url, ground, out)
    except fw_vehicle.FirmwareError as exc:
        raise RunError(f"{mission.name}: {exc}") from None


def firmware_finish(
    mission: Mission, out: Path, extra: dict[str, Any], aborted: str | None
) -> None:
    """The firmware's tick log as ``vehicle.csv`` and its counters into ``extra`` (a flight
    cut short keeps whatever the firmware left)."""
    from missions import fw_vehicle

    try:
        counters = fw_vehicle.finish(out)
    except fw_vehicle.FirmwareError as exc:
        if aborted is None:
            raise RunError(f"{mission.name}: {exc}") from None
        return
    extra.setdefault("link_counters", {})["firmware"] = counters


@dataclass
class _Flight:
    """The processes of one flight (and the MAVSDK driver), stopped whatever happens."""

    vehicle: Proc | None = None
    plant: Proc | None = None
    driver: Any = None
    recorder: Any = None  # someone else's vehicle: its telemetry streams, recorded

    def stop(self, options: RunOptions) -> None:
        if self.driver is not None:
            self.driver.close()
        stop_process(self.plant)
        rc_vehicle = stop_process(self.vehicle)
        if self.vehicle is not None and rc_vehicle not in (0, None, -signal.SIGTERM):
            say(options, f"run: vehicle exited with status {rc_vehicle}\n{tail(self.vehicle)}")


def fly_processes(mission: Mission, out: Path, options: RunOptions) -> dict[str, Any]:
    """Fly ``mission`` with processes, in one of three setups: our plant and our vehicle (the
    default); our vehicle on someone else's plant (``options.plant_url``: the vehicle logs
    the plant as it sees it); someone else's vehicle on our plant (``options.vehicle_url``:
    its side of the flight from its telemetry streams). The run's figures for metrics.json."""
    from missions.mavsdk_driver import DriverError

    fl = _Flight()
    with contextlib.ExitStack() as stack:
        if options.plant_url:
            plant_url, vehicle_hil = None, options.plant_url
        elif options.vehicle_url:
            plant_url, vehicle_hil = external_vehicle_hil(mission, options), ""
        else:
            plant_url, vehicle_hil = _hil_urls(mission, options, stack)
        try:
            api_url = options.vehicle_url or _start_vehicle(
                fl, mission, out, options, vehicle_hil, external_plant=plant_url is None)
            _prepare_vehicle(fl, mission, out, options, api_url, stack)
            if plant_url is None:
                return _follow_external_plant(mission, fl.vehicle, out, options)
            return _fly_our_plant(fl, mission, out, options, plant_url)
        except DriverError as exc:
            more = f"\n{tail(fl.vehicle)}" if fl.vehicle else ""
            raise RunError(f"{mission.name}: {exc}{more}") from None
        finally:
            fl.stop(options)


def _start_vehicle(fl: _Flight, mission: Mission, out: Path, options: RunOptions,
                   vehicle_hil: str, external_plant: bool) -> str:
    """Start our vehicle (``quadhil vehicle``, or the C firmware) on ``vehicle_hil``; the
    URL of its ground link for MAVSDK."""
    if not vehicle_hil:
        raise RunError("serial runs on a named device need --vehicle URL (the board's ground link)")
    api_port = free_port(socket.SOCK_DGRAM)
    api_url = f"udpin://127.0.0.1:{api_port}"
    argv = [
        options.python, "-m", "missions.cli", "vehicle",
        "--hil", vehicle_hil,
        "--mission", str(_vehicle_model_file(mission, out)),
        "--api", f"udpout:127.0.0.1:{api_port}",
        "--log", str(out / "vehicle.parquet"),
        "--api-tlog", str(out / "ground.tlog"),
        "--summary-json", str(out / "vehicle_summary.json"),
    ]  # fmt: skip
    if options.gcs_url:
        argv += ["--api", options.gcs_url]
    if options.signing_key:
        argv += ["--signing-key", options.signing_key]
    if external_plant:  # someone else's plant: the vehicle logs what it sees
        argv += [
            "--truth-log", str(out / "plant.csv"),
            "--tlog", str(out / "flight.tlog"),
            "--duration-s", str(mission.duration_s),
        ]  # fmt: skip
    if options.vehicle_program == "firmware":  # the C firmware instead
        argv = _firmware_argv(mission, options, vehicle_hil, api_port, out)
    fl.vehicle = start_process("vehicle", argv, out / "vehicle.log", options.progress)
    say(options, f"run: {mission.name}: vehicle started (HIL {vehicle_hil}, ground {api_url})")
    return api_url


def _prepare_vehicle(fl: _Flight, mission: Mission, out: Path, options: RunOptions,
                     api_url: str, stack: contextlib.ExitStack) -> None:
    """Through MAVSDK: the [controller] parameters, the controller events as mission items,
    arm, start the mission (someone else's vehicle: its streams recorded from now on)."""
    from controller.core.parameters import PARAM_SPECS
    from missions.mavsdk_driver import VehicleDriver

    driver = fl.driver = stack.enter_context(VehicleDriver(
        api_url, log_path=out / "mavsdk.log", gone=exited(fl.vehicle)))
    if options.vehicle_url:
        from missions.vehicle_stream import StreamRecorder

        fl.recorder = StreamRecorder(driver.system)
        stack.callback(fl.recorder.close)
    kinds = {s.name: s.kind for s in PARAM_SPECS}
    driver.set_params(dict(mission.controller), kinds)
    driver.upload_mission(mission.mission_items())
    driver.arm()
    if mission.controller_events:
        driver.start_mission()
    say(
        options,
        f"run: {mission.name}: {len(mission.controller)} parameters set, "
        f"{len(mission.controller_events)} mission items uploaded, armed",
    )


def _fly_our_plant(fl: _Flight, mission: Mission, out: Path, options: RunOptions,
                   plant_url: str) -> dict[str, Any]:
    """Start our plant on ``plant_url`` and wait for the flight's end; the run's figures
    (``FlightAborted`` when the plant or the vehicle did not finish it)."""
    argv = [
        options.python, "-m", "missions.cli", "plant",
        "--hil", plant_url,
        "--mission", str(out / "mission.toml"),
        "--log", str(out / "plant.parquet"),
        "--tlog", str(out / "flight.tlog"),
        "--mode", mission.mode,
        "--policy", mission.policy,
        "--boot-timeout-s", str(PLANT_BOOT_TIMEOUT_S),
        *(["--reply-timeout-s", str(options.reply_timeout_s)] if options.reply_timeout_s else []),
        "--summary-json", str(out / "plant_summary.json"),
        *(["--signing-key", options.signing_key] if options.signing_key else []),
    ]  # fmt: skip
    t0 = time.perf_counter()
    plant = fl.plant = start_process(
        "plant", argv, out / "plant.log", options.progress,
        echo=lambda line: line.startswith(_PLANT_PROGRESS),
    )
    vehicle = fl.vehicle
    timeout_s = options.wall_timeout_s or 60.0 + 20.0 * mission.duration_s
    rc, why = _wait_plant(plant, vehicle, timeout_s)
    wall = time.perf_counter() - t0
    plant.reader.join(timeout=2.0)
    summary = read_json(out / "plant_summary.json")
    extra = _plant_extra(mission, summary, wall)
    if why is None and rc != 0:
        pv = (summary or {}).get("verdict") or {}
        if pv.get("status") in (None, "ok", "aborted"):
            why = f"the plant exited with status {rc}" + (
                f": {pv['reason']}" if pv.get("reason") else ""
            )
    if why is not None:
        say(
            options,
            f"run: {mission.name}: {why}\n{tail(plant)}"
            + (f"\n{tail(vehicle)}" if vehicle else ""),
        )
        raise FlightAborted(why, extra)
    if vehicle is not None and vehicle.popen.poll() is not None and rc == 0:
        raise FlightAborted(f"the vehicle exited early (status {vehicle.popen.returncode})", extra)
    if fl.recorder is not None:
        _vehicle_side_from_stream(mission, fl.recorder, out,
                                  (summary or {}).get("armed_reply_t_us"))
    return extra


def _wait_plant(plant: Proc, vehicle: Proc | None, timeout_s: float) -> tuple[int, str | None]:
    """Wait for the plant to end; (its status, None) or, when the vehicle died first or the
    wall-time limit passed, (status after stopping it, why). A dead vehicle is seen within
    ``_WATCH_S`` and the plant stopped with SIGTERM, so its logs and summary are written."""
    give_up = time.monotonic() + timeout_s
    while True:
        try:
            return plant.popen.wait(_WATCH_S), None
        except subprocess.TimeoutExpired:
            pass
        if vehicle is not None and vehicle.popen.poll() is not None:
            why = f"the vehicle exited during the flight (status {vehicle.popen.returncode})"
            return stop_process(plant) or 0, why
        if time.monotonic() > give_up:
            why = f"the plant did not finish within {timeout_s:g} s of wall time"
            return stop_process(plant) or 0, why


def read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _plant_extra(mission: Mission, summary: dict[str, Any] | None, wall: float) -> dict[str, Any]:
    """The run figures of ``metrics.json`` from the plant's summary (None: none written)."""
    extra: dict[str, Any] = {
        "link": mission.link,
        "mode": mission.mode,
        "plant_process_wall_s": wall,
    }
    if summary is None:
        return extra
    extra.update(
        {
            "flight_wall_s": summary.get("wall_time_s"),
            "real_time_factor": summary.get("real_time_factor"),
            "plant_ticks": summary.get("ticks"),
            "boot_ticks": summary.get("boot_ticks"),
            "link_counters": {"plant": summary.get("counters")},
            "realtime": summary.get("realtime"),
            "plant_end": {
                k: summary.get(k)
                for k in ("ended", "link_losses", "first_link_loss_s", "ground_hit", "verdict")
            },
        }
    )
    return extra


def _follow_external_plant(
    mission: Mission, vehicle: Proc | None, out: Path, options: RunOptions
) -> dict[str, Any]:
    """A plant that is not ours flies the mission: our vehicle logs the plant as its
    HIL_STATE_QUATERNION shows it (``plant.csv`` with NaN where no HIL message tells, e.g.
    rotor speeds), writes the tlog, and ends after the mission's duration."""
    if vehicle is None:
        raise RunError(
            f"{mission.name}: with both --plant and --vehicle nothing of the flight runs "
            "here to log it; start one of them through this runner"
        )
    t0 = time.perf_counter()
    timeout_s = 120.0 + 20.0 * mission.duration_s
    say(
        options,
        f"run: {mission.name}: flying the plant at {options.plant_url} for "
        f"{mission.duration_s} s of mission time",
    )
    absent = time.monotonic() + PLANT_ABSENT_S
    while not any("sensor data flowing" in line for line in vehicle.lines):
        if vehicle.popen.poll() is not None:
            break
        if time.monotonic() > absent:
            raise RunError(
                f"{mission.name}: no plant at {options.plant_url}: the vehicle got no "
                f"HIL_SENSOR within {PLANT_ABSENT_S:g} s\n{tail(vehicle)}"
            )
        time.sleep(_WATCH_S / 2)
    try:
        rc = vehicle.popen.wait(timeout_s)
    except subprocess.TimeoutExpired:
        raise RunError(
            f"{mission.name}: the flight did not end within {timeout_s:g} s of wall "
            f"time (is the plant at {options.plant_url} running?)\n"
            f"{tail(vehicle)}"
        ) from None
    wall = time.perf_counter() - t0
    vehicle.reader.join(timeout=2.0)
    if rc != 0:
        raise RunError(f"{mission.name}: the vehicle exited with status {rc}\n{tail(vehicle)}")
    summary = json.loads((out / "vehicle_summary.json").read_text(encoding="utf-8"))
    return {
        "link": f"external plant {options.plant_url}",
        "mode": mission.mode,
        "flight_wall_s": wall,
        "real_time_factor": mission.duration_s / wall,
        "link_counters": {"vehicle": summary["counters"]},
        "plant_observed_by_vehicle": True,
    }

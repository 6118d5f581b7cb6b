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

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from missions.mission_file import Mission
from missions.processes import die_with_parent, terminate

if TYPE_CHECKING:
    from missions.metrics import Telemetry
    from missions.verdict import FlightVerdict

SERIAL_BAUD = 2_000_000  # 1 kHz HIL needs > 1.03 Mbaud (the armed actuator frame is 93 B)
PLANT_BOOT_TIMEOUT_S = 60.0
_PLANT_PROGRESS = ("plant: mission t", "plant: waiting")  # the plant's progress lines
_WATCH_S = 0.1  # how often the runner looks at its processes during a flight
PLANT_ABSENT_S = 2.0  # --plant URL: the vehicle must get sensor data within this
LOG_CHOICES = ("telemetry", "all")  # RunOptions.logs


class RunError(RuntimeError):
    """The flight could not be flown or its outputs not written; the message says why."""


class FlightAborted(RunError):
    """The flight started but did not reach its end: ``reason`` says why, ``extra`` holds the
    run figures known so far (the outputs are still built from the tick logs)."""

    def __init__(self, reason: str, extra: dict[str, Any] | None = None):
        super().__init__(reason)
        self.reason = reason
        self.extra = extra or {}


@dataclass(frozen=True)
class RunOptions:
    """How to fly a mission.

    out_dir : where the outputs go (created).
    link : overrides ``[mission] link`` (udp | tcp | serial | memory).
    realtime : overrides ``[mission] mode`` with "realtime".
    plant_url : a running plant's HIL server URL (e.g. ``tcp:127.0.0.1:4560``): the runner
        does not start a plant; the vehicle it starts connects there.
    vehicle_url : a running vehicle's MAVSDK URL (e.g. ``udpin://127.0.0.1:14540``): the
        runner does not start a vehicle and flies the one that talks there; its side of the
        flight comes from its telemetry streams (``missions.vehicle_stream``).
    hil_url : with ``vehicle_url``, the plant's HIL server, where that vehicle connects
        (default per link: ``tcpin:127.0.0.1:4560``, ``udpin:127.0.0.1:14560``, or
        ``serial_device``).
    serial_device : for link "serial", the plant's device (``/dev/ttyACM0``); None: a
        pseudo-terminal pair is made and the vehicle gets the other end.
    gcs_url : an extra ground link of the vehicle (QGroundControl, MAVProxy); None: none.
    progress : stream for progress lines (None: quiet).
    plots : write plots/*.png (batch runs may skip them).
    logs : "telemetry": the processes' tick logs as Parquet only (``plant.parquet``,
        ``vehicle.parquet``); "all": also as ``plant.csv`` and ``vehicle.csv``.
    vehicle_program : "python" (``quadhil vehicle``) or "firmware" (the C firmware's host
        build, ``missions.fw_vehicle``).
    autopilot : who flies the plant: "none" (our vehicle) or a real autopilot SITL from
        ``AUTOPILOTS``: "px4" (PX4 on our plant, ``missions.px4_run``) or "ardupilot"
        (ArduCopter on the JSON link, ``missions.ardupilot_flight``).
    ardupilot_build : the ArduPilot SITL build (default: $ARDUPILOT_SITL_BUILD).
    px4_build : for "px4", the PX4 SITL build folder (bin/px4, etc/).
    reply_timeout_s : the plant's strict lockstep wait for a reply (None: the plant's 2 s); an
        emulated board on a busy host needs longer.
    signing_key : MAVLink 2 signing of the HIL link (64 hex digits or a key file), given to
        the plant and the vehicle this runner starts (None: unsigned).
    """

    out_dir: Path
    link: str | None = None
    realtime: bool = False
    plant_url: str | None = None
    vehicle_url: str | None = None
    hil_url: str | None = None
    serial_device: str | None = None
    baud: int = SERIAL_BAUD
    gcs_url: str | None = "udpout:127.0.0.1:14550"
    progress: TextIO | None = field(default=sys.stderr, repr=False)
    python: str = sys.executable
    plots: bool = True
    logs: str = "telemetry"
    reply_timeout_s: float | None = None
    wall_timeout_s: float | None = None  # the plant's wall-time limit (None: 60 s + 20 x duration)
    vehicle_program: str = "python"
    autopilot: str = "none"
    ardupilot_build: str | None = None
    px4_build: str | None = None
    signing_key: str | None = None


@dataclass(frozen=True)
class RunResult:
    """What a run produced (``telemetry``: the columns of ``telemetry_csv``; ``verdict``:
    ``missions.verdict.FlightVerdict``, also ``metrics["status"]`` and ``metrics["verdict"]``).
    """

    out_dir: Path
    telemetry_csv: Path
    metrics: dict[str, Any]
    plots: list[Path]
    wall_s: float
    telemetry: Telemetry = field(repr=False, compare=False)
    verdict: FlightVerdict = field(default=None, compare=False)  # type: ignore[assignment]

    @property
    def ok(self) -> bool:
        return self.verdict.ok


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
            extra = _fly_processes(mission, out, options)
    except FlightAborted as exc:
        extra, aborted = exc.extra, exc.reason
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM through run_cli: the processes were stopped
        extra, aborted = {}, "interrupted"
    if firmware:
        _firmware_finish(mission, out, extra, aborted)
    wall_s = time.perf_counter() - t0
    return _outputs(mission, out, extra, wall_s, options, aborted, plotter)


def _say(options: RunOptions, text: str) -> None:
    if options.progress is not None:
        print(text, file=options.progress, flush=True)


def _fly_ardupilot(mission: Mission, out: Path, options: RunOptions) -> dict[str, Any]:
    from missions.ardupilot_flight import FlightError, fly_ardupilot
    from missions.ardupilot_sitl import SitlError
    from plant.process.simulator_link import PlantRunError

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
    from controller.core.flight_core import VEHICLE_LOG_COLUMNS, FlightCore
    from hil_bridge.ticklog import TickLog
    from plant.process.simulator_link import run_memory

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
            _say(
                options,
                f"run: {mission.name}: t = {n / mission.rate_hz:6.2f} s "
                f"({2000 / mission.rate_hz / (now - t_last):5.1f}x real time)",
            )
            t_last = now
        return act

    _say(options, f"run: {mission.name}: in memory, lockstep, {mission.duration_s} s")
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


# -- processes ----------------------------------------------------------------------------
def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port that is free on 127.0.0.1 right now (UDP or TCP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class _Proc:
    name: str
    popen: subprocess.Popen
    log_path: Path
    lines: list[str] = field(default_factory=list)
    reader: threading.Thread | None = None


def _start(
    name: str,
    argv: list[str],
    log_path: Path,
    options: RunOptions,
    echo: Callable[[str], bool] | None = None,
) -> _Proc:
    log = open(log_path, "w", encoding="utf-8")  # noqa: SIM115 (closed by the reader thread)
    env = dict(os.environ, PYTHONUNBUFFERED="1", MAVLINK20="1")
    popen = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        env=env,
        text=True,
        bufsize=1,
        start_new_session=True,
        preexec_fn=die_with_parent,
    )
    proc = _Proc(name, popen, log_path)

    def pump() -> None:
        with log:
            for line in popen.stdout:
                log.write(line)
                log.flush()
                proc.lines.append(line.rstrip("\n"))
                if echo is not None and echo(line) and options.progress is not None:
                    print(line.rstrip("\n"), file=options.progress, flush=True)

    proc.reader = threading.Thread(target=pump, name=f"{name}-output", daemon=True)
    proc.reader.start()
    return proc


def _stop(proc: _Proc | None, timeout_s: float = 5.0) -> int | None:
    """Stop a process we started: SIGTERM (clean stop, logs flushed), then SIGKILL."""
    if proc is None:
        return None
    rc = terminate(proc.popen, timeout_s)
    if proc.reader is not None:
        proc.reader.join(timeout=2.0)
    return rc


def _exited(proc: _Proc | None) -> Callable[[], str | None] | None:
    """For ``VehicleDriver(gone=)``: why ``proc`` is no more (None while it runs)."""
    if proc is None:
        return None
    return lambda: (None if proc.popen.poll() is None
                    else f"the {proc.name} exited with status {proc.popen.returncode}")


def _tail(proc: _Proc, n: int = 12) -> str:
    return "\n".join(f"  {proc.name}> {line}" for line in proc.lines[-n:])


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


def _external_vehicle_hil(mission: Mission, options: RunOptions) -> str:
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


def _firmware_finish(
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


def _fly_processes(mission: Mission, out: Path, options: RunOptions) -> dict[str, Any]:
    from controller.core.parameters import PARAM_SPECS
    from missions.mavsdk_driver import DriverError, VehicleDriver

    cli = [options.python, "-m", "missions.cli"]
    vehicle = plant = None
    driver = None
    with contextlib.ExitStack() as stack:
        if options.plant_url:
            plant_url, vehicle_hil = None, options.plant_url
        elif options.vehicle_url:
            plant_url, vehicle_hil = _external_vehicle_hil(mission, options), ""
        else:
            plant_url, vehicle_hil = _hil_urls(mission, options, stack)
        recorder = None
        try:
            if options.vehicle_url:
                api_url = options.vehicle_url
            else:
                if not vehicle_hil:
                    raise RunError(
                        "serial runs on a named device need --vehicle URL (the board's ground link)"
                    )
                api_port = free_port(socket.SOCK_DGRAM)
                api_url = f"udpin://127.0.0.1:{api_port}"
                argv = [
                    *cli,
                    "vehicle",
                    "--hil",
                    vehicle_hil,
                    "--mission",
                    str(_vehicle_model_file(mission, out)),
                    "--api",
                    f"udpout:127.0.0.1:{api_port}",
                    "--log",
                    str(out / "vehicle.parquet"),
                    "--api-tlog",
                    str(out / "ground.tlog"),
                    "--summary-json",
                    str(out / "vehicle_summary.json"),
                ]
                if options.gcs_url:
                    argv += ["--api", options.gcs_url]
                if options.signing_key:
                    argv += ["--signing-key", options.signing_key]
                if plant_url is None:  # someone else's plant: the vehicle logs what it sees
                    argv += [
                        "--truth-log",
                        str(out / "plant.csv"),
                        "--tlog",
                        str(out / "flight.tlog"),
                        "--duration-s",
                        str(mission.duration_s),
                    ]
                if options.vehicle_program == "firmware":  # the C firmware instead
                    argv = _firmware_argv(mission, options, vehicle_hil, api_port, out)
                vehicle = _start("vehicle", argv, out / "vehicle.log", options)
                _say(
                    options,
                    f"run: {mission.name}: vehicle started (HIL {vehicle_hil}, ground {api_url})",
                )
            driver = stack.enter_context(VehicleDriver(
                api_url, log_path=out / "mavsdk.log", gone=_exited(vehicle)))
            if options.vehicle_url:
                from missions.vehicle_stream import StreamRecorder

                recorder = StreamRecorder(driver.system)
                stack.callback(recorder.close)
            kinds = {s.name: s.kind for s in PARAM_SPECS}
            driver.set_params(dict(mission.controller), kinds)
            driver.upload_mission(mission.mission_items())
            driver.arm()
            if mission.controller_events:
                driver.start_mission()
            _say(
                options,
                f"run: {mission.name}: {len(mission.controller)} parameters set, "
                f"{len(mission.controller_events)} mission items uploaded, armed",
            )
            if plant_url is None:
                return _follow_external_plant(mission, vehicle, out, options)
            argv = [
                *cli,
                "plant",
                "--hil",
                plant_url,
                "--mission",
                str(out / "mission.toml"),
                "--log",
                str(out / "plant.parquet"),
                "--tlog",
                str(out / "flight.tlog"),
                "--mode",
                mission.mode,
                "--policy",
                mission.policy,
                "--boot-timeout-s",
                str(PLANT_BOOT_TIMEOUT_S),
                *(
                    ["--reply-timeout-s", str(options.reply_timeout_s)]
                    if options.reply_timeout_s
                    else []
                ),
                "--summary-json",
                str(out / "plant_summary.json"),
                *(["--signing-key", options.signing_key] if options.signing_key else []),
            ]
            t0 = time.perf_counter()
            plant = _start(
                "plant",
                argv,
                out / "plant.log",
                options,
                echo=lambda line: line.startswith(_PLANT_PROGRESS),
            )
            timeout_s = options.wall_timeout_s or 60.0 + 20.0 * mission.duration_s
            rc, why = _wait_plant(plant, vehicle, timeout_s)
            wall = time.perf_counter() - t0
            plant.reader.join(timeout=2.0)
            summary = _read_json(out / "plant_summary.json")
            extra = _plant_extra(mission, summary, wall)
            if why is None and rc != 0:
                pv = (summary or {}).get("verdict") or {}
                if pv.get("status") in (None, "ok", "aborted"):
                    why = f"the plant exited with status {rc}" + (
                        f": {pv['reason']}" if pv.get("reason") else ""
                    )
            if why is not None:
                _say(
                    options,
                    f"run: {mission.name}: {why}\n{_tail(plant)}"
                    + (f"\n{_tail(vehicle)}" if vehicle else ""),
                )
                raise FlightAborted(why, extra)
            if vehicle is not None and vehicle.popen.poll() is not None and rc == 0:
                raise FlightAborted(
                    f"the vehicle exited early (status {vehicle.popen.returncode})", extra
                )
            if recorder is not None:
                _vehicle_side_from_stream(mission, recorder, out,
                                          (summary or {}).get("armed_reply_t_us"))
            return extra
        except DriverError as exc:
            tail = f"\n{_tail(vehicle)}" if vehicle else ""
            raise RunError(f"{mission.name}: {exc}{tail}") from None
        finally:
            if driver is not None:
                driver.close()
            _stop(plant)
            rc_vehicle = _stop(vehicle)
            if vehicle is not None and rc_vehicle not in (0, None, -signal.SIGTERM):
                _say(options, f"run: vehicle exited with status {rc_vehicle}\n{_tail(vehicle)}")


def _wait_plant(plant: _Proc, vehicle: _Proc | None, timeout_s: float) -> tuple[int, str | None]:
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
            return _stop(plant) or 0, why
        if time.monotonic() > give_up:
            why = f"the plant did not finish within {timeout_s:g} s of wall time"
            return _stop(plant) or 0, why


def _read_json(path: Path) -> dict[str, Any] | None:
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
    mission: Mission, vehicle: _Proc | None, out: Path, options: RunOptions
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
    _say(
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
                f"HIL_SENSOR within {PLANT_ABSENT_S:g} s\n{_tail(vehicle)}"
            )
        time.sleep(_WATCH_S / 2)
    try:
        rc = vehicle.popen.wait(timeout_s)
    except subprocess.TimeoutExpired:
        raise RunError(
            f"{mission.name}: the flight did not end within {timeout_s:g} s of wall "
            f"time (is the plant at {options.plant_url} running?)\n"
            f"{_tail(vehicle)}"
        ) from None
    wall = time.perf_counter() - t0
    vehicle.reader.join(timeout=2.0)
    if rc != 0:
        raise RunError(f"{mission.name}: the vehicle exited with status {rc}\n{_tail(vehicle)}")
    summary = json.loads((out / "vehicle_summary.json").read_text(encoding="utf-8"))
    return {
        "link": f"external plant {options.plant_url}",
        "mode": mission.mode,
        "flight_wall_s": wall,
        "real_time_factor": mission.duration_s / wall,
        "link_counters": {"vehicle": summary["counters"]},
        "plant_observed_by_vehicle": True,
    }


# -- outputs ------------------------------------------------------------------------------
def _with_vehicle_counters(out: Path, extra: dict[str, Any]) -> dict[str, Any]:
    """``extra`` with our vehicle's side of the links (HIL counters, ground link), when it
    wrote its summary."""
    vehicle = _read_json(out / "vehicle_summary.json")
    if vehicle is None:
        return extra
    return dict(extra, link_counters={**extra.get("link_counters", {}),
                                      "vehicle": vehicle["counters"]},
                ground_link_counters=vehicle.get("ground"))


def _write_metrics(out: Path, metrics: dict[str, Any]) -> None:
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")


def _outputs(
    mission: Mission,
    out: Path,
    extra: dict[str, Any],
    wall_s: float,
    options: RunOptions,
    aborted: str | None = None,
    plotter: Any = None,
) -> RunResult:
    from hil_bridge.ticklog import read_ticklog, write_csv, write_log
    from missions.metrics import Telemetry, compute_metrics
    from missions.telemetry import TELEMETRY_COLUMNS, TelemetryError, join_logs
    from missions.verdict import LinkHealth, judge_flight

    try:
        data = join_logs(out / "plant.csv", out / "vehicle.csv")
    except TelemetryError as exc:
        why = f"{aborted}; " if aborted else ""
        if aborted:  # no telemetry to judge (e.g. a vehicle killed before its first flush)
            from missions.verdict import ABORTED, FlightVerdict

            verdict = FlightVerdict(ABORTED, f"{aborted} (no telemetry: {exc})")
            _write_metrics(out, {"status": ABORTED, "verdict": verdict.as_dict(),
                                 **_with_vehicle_counters(out, extra), "run_wall_s": wall_s})
        raise RunError(f"{mission.name}: {why}{exc}") from None
    telemetry_csv = out / "telemetry.csv"
    write_log(out / "telemetry.parquet", TELEMETRY_COLUMNS, data)
    if plotter is not None:
        plotter.draw(out)  # drawn in their processes while the metrics are computed
    write_csv(telemetry_csv, TELEMETRY_COLUMNS, data)
    if options.logs == "all":  # the processes' own logs as text too
        for name in ("plant.csv", "vehicle.csv"):
            if not (out / name).is_file():
                write_csv(out / name, *read_ticklog(out / name))
    tel = Telemetry.from_rows(TELEMETRY_COLUMNS, data)  # the file's values, bit for bit
    if aborted is None and tel.n and tel.t_s[-1] + 1.5 / mission.rate_hz < mission.duration_s:
        aborted = f"the flight ended at t = {tel.t_s[-1]:.3f} s of {mission.duration_s:g} s"
    verdict = judge_flight(
        tel, link=LinkHealth.from_plant_summary(extra.get("plant_end")), aborted=aborted
    )
    extra = _with_vehicle_counters(out, dict(extra, run_wall_s=wall_s, rows=tel.n))
    metrics = compute_metrics(tel, mission, extra=extra)
    metrics = {"status": verdict.status, "verdict": verdict.as_dict(), **metrics}
    _write_metrics(out, metrics)
    plots = _collect_plots(plotter, mission)
    _say(
        options,
        f"run: {mission.name}: {tel.n} ticks, {metrics['flight_s']:.2f} s of flight, "
        f"{extra.get('real_time_factor') or float('nan'):.1f}x real time; outputs "
        f"in {out}",
    )
    return RunResult(out, telemetry_csv, metrics, plots, wall_s, tel, verdict)


def _collect_plots(plotter: Any, mission: Mission) -> list[Path]:
    if plotter is None:
        return []
    from missions.plot_process import PlotError

    try:
        return plotter.collect()
    except PlotError as exc:
        raise RunError(f"{mission.name}: {exc}") from None

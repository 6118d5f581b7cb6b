"""The C firmware as the vehicle of a run (``quadhil run MISSION --vehicle-program firmware``).

Software in the loop: the host build of ``firmware/`` (``quadhil-fw``, the paper's law in C
behind the same MAVLink HIL and ground links as ``quadhil vehicle``) takes the Python
vehicle's place. The runner builds it if needed (``make -C firmware host``), starts it with
the mission's design model on its command line (what a board has compiled in), and drives
it through MAVSDK on its ground link exactly as it drives the Python vehicle: parameters,
mission upload, arming. Over ``--link serial`` the HIL link is a pseudo-terminal pair at the
runner's baud rate (2 Mbaud: ``quadhil link budget`` asks more than 1.03 Mbaud for 1 kHz).

The firmware writes its tick log (``vehicle.csv.bin``, ``hil_bridge.ticklog``'s binary
form, the columns of ``controller.core.vehicle_log.VEHICLE_LOG_COLUMNS``) and, when stopped, its
counters of bad input and protocol traffic (``firmware_counters.json``); ``finish`` turns
the log into ``vehicle.csv`` for the telemetry join.
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path
from typing import Any

FIRMWARE_DIR = Path(__file__).resolve().parents[1] / "firmware"
HOST_PROGRAM = FIRMWARE_DIR / "build" / "host" / "quadhil-fw"
COUNTERS_FILE = "firmware_counters.json"
VEHICLE_PROGRAMS = ("python", "firmware")


class FirmwareError(RuntimeError):
    """The firmware could not be built or cannot fly this mission; the message says why."""


def build_host() -> Path:
    """``make -C firmware host`` (nothing to do when up to date); the program's path."""
    from missions.firmware_build import FirmwareBuildError, build, c_compiler

    if c_compiler() is None:
        raise FirmwareError("building the firmware needs a C compiler ($CC or cc): none found")
    try:
        build("host")
    except FirmwareBuildError as exc:
        raise FirmwareError(str(exc)) from None
    return HOST_PROGRAM


def design_options(mission: Any) -> list[str]:
    """``--design KEY=VALUE`` for every field of the mission's design model."""
    from controller.law.params import DesignParams

    design = DesignParams.from_mapping(mission.design, source=f"{mission.source} [design]")
    out: list[str] = []
    for f in fields(design):
        value = getattr(design, f.name)
        text = (
            ",".join(repr(float(v)) for v in value)
            if isinstance(value, tuple)
            else repr(float(value))
        )
        out += ["--design", f"{f.name}={text}"]
    return out


def link_timeout_s(mission: Any) -> float:
    """The firmware's HIL link timeout: 1 s in real time (``quadhil vehicle``'s default); in
    lockstep 5 s, longer than the plant's own strict wait (2 s), so that a stalled line ends
    the run at the plant with its error naming the tick, not as a disarm here."""
    return 5.0 if mission.mode == "lockstep" else 1.0


def vehicle_argv(
    program: Path, mission: Any, hil_url: str, ground_url: str, out: Path
) -> list[str]:
    """The command line of the firmware vehicle for ``mission``."""
    if mission.law != "paper":
        raise FirmwareError(
            f"{mission.name}: the firmware flies the paper's law only ([controller] law = "
            f"{mission.law!r}); fly it with --vehicle-program python"
        )
    return [
        str(program),
        "--hil",
        hil_url,
        "--ground",
        ground_url,
        *design_options(mission),
        "--geometry",
        mission.geometry,
        "--estimator",
        mission.estimator,
        "--rate-hz",
        str(mission.rate_hz),
        "--log",
        str(out / "vehicle.csv"),
        "--counters",
        str(out / COUNTERS_FILE),
    ]


def finish(out: Path) -> dict[str, Any]:
    """After the firmware stopped: ``vehicle.csv`` from its binary tick log; its counters."""
    from hil_bridge.ticklog import read_ticklog, write_csv

    binary = out / "vehicle.csv.bin"
    if not binary.is_file():
        raise FirmwareError(f"{binary}: the firmware wrote no tick log")
    columns, data = read_ticklog(out / "vehicle.csv")  # reads the .bin: no CSV yet
    write_csv(out / "vehicle.csv", columns, data)
    binary.unlink()
    path = out / COUNTERS_FILE
    if not path.is_file():
        raise FirmwareError(f"{path}: the firmware did not write its counters (killed?)")
    return json.loads(path.read_text(encoding="utf-8"))

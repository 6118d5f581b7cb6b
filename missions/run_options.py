"""What a run is asked to do and what it produced: ``RunOptions``, ``RunResult``, the errors
of a run (``RunError``, ``FlightAborted``) and its progress lines (``say``). Used by the
runner (``missions.runner``) and its parts.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

if TYPE_CHECKING:
    from missions.metrics import Telemetry
    from missions.verdict import FlightVerdict

SERIAL_BAUD = 2_000_000  # 1 kHz HIL needs > 1.03 Mbaud (the armed actuator frame is 93 B)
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


def say(options: RunOptions, text: str) -> None:
    if options.progress is not None:
        print(text, file=options.progress, flush=True)

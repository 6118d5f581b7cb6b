"""``quadhil run MISSION --out DIR``: fly one mission (a file or a shipped mission's name).

The last line on stderr is the flight's verdict (``missions.verdict``); exit status 0 only
when it is ``ok``, 1 for lost control, link lost or aborted (the outputs are written all the
same), 2 for an invalid mission. SIGTERM stops the run as Ctrl-C does, outputs kept."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from missions.mission_file import LINKS, MissionError, load_mission, shipped_missions
from missions.run_options import LOG_CHOICES, SERIAL_BAUD, RunError, RunOptions
from missions.runner import AUTOPILOT_CHOICES, run_mission


def add_arguments(parser: argparse.ArgumentParser) -> None:
    p = parser
    p.add_argument(
        "mission",
        metavar="MISSION",
        help="mission file, or a shipped mission: " + ", ".join(shipped_missions()),
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument(
        "--link",
        choices=LINKS,
        default=None,
        help="override [mission] link (memory: one process, no MAVSDK)",
    )
    p.add_argument(
        "--realtime",
        action="store_true",
        help="fly in real time (the plant paces itself on the wall clock)",
    )
    p.add_argument("--seed", type=int, default=None, help="override [mission] seed")
    p.add_argument(
        "--plant",
        metavar="URL",
        default=None,
        help="use a running plant at this HIL URL instead of starting one",
    )
    p.add_argument(
        "--vehicle",
        metavar="URL",
        default=None,
        help="use a running vehicle: the URL to reach it, e.g. udpin:127.0.0.1:14540 (pymavlink's "
        "spelling, as every URL option; MAVSDK's udpin://127.0.0.1:14540 is accepted too)",
    )
    p.add_argument(
        "--hil",
        metavar="URL",
        default=None,
        help="with --vehicle: the plant's HIL server, where that vehicle connects "
        "(default tcpin:127.0.0.1:4560 / udpin:127.0.0.1:14560 by --link)",
    )
    p.add_argument(
        "--serial-device",
        metavar="DEV",
        default=None,
        help="serial link: the plant's device (default: a pseudo-terminal pair)",
    )
    p.add_argument(
        "--baud",
        type=int,
        default=SERIAL_BAUD,
        help=f"serial baud rate (default {SERIAL_BAUD}: 1 kHz HIL needs more than "
        "1.03 Mbaud, see `quadhil link budget`)",
    )
    p.add_argument(
        "--gcs",
        metavar="URL",
        default="udpout:127.0.0.1:14550",
        help="extra ground link of the vehicle for QGC/MAVProxy ('' for none)",
    )
    p.add_argument(
        "--vehicle-program",
        choices=("python", "firmware", "firmware-qemu"),
        default="python",
        help="the vehicle this runner starts: quadhil vehicle (python), the C firmware's "
        "host build (firmware: built with make -C firmware host if needed), or the firmware "
        "on QEMU's emulated Cortex-M4F (firmware-qemu: mps2-an386, its UARTs on ptys)",
    )
    p.add_argument(
        "--ardupilot-build",
        metavar="DIR",
        default=None,
        help="ArduPilot SITL build with bin/arducopter and params/copter.parm "
        "(default $ARDUPILOT_SITL_BUILD)",
    )
    p.add_argument(
        "--autopilot",
        choices=AUTOPILOT_CHOICES,
        default="none",
        help="who flies the plant: none (our vehicle, default) or a real autopilot SITL "
        "(px4: PX4 takes off to start_height_m, flies the mission's attitude events as "
        "offboard set points, lands; ardupilot: ArduCopter on ArduPilot's JSON physics link, "
        "the attitude events as GUIDED targets)",
    )
    p.add_argument(
        "--px4-build",
        metavar="DIR",
        default=os.environ.get("PX4_SITL_BUILD"),
        help="with --autopilot px4: the PX4 SITL build (bin/px4, etc/; default "
        "$PX4_SITL_BUILD)",
    )
    p.add_argument(
        "--no-plots",
        action="store_true",
        help="do not draw plots/*.png (draw them later with `quadhil plot DIR`)",
    )
    p.add_argument(
        "--logs",
        choices=LOG_CHOICES,
        default="telemetry",
        help="telemetry (default): telemetry.csv and .parquet, the plant's and the vehicle's "
        "own tick logs as plant.parquet and vehicle.parquet; all: those also as plant.csv and "
        "vehicle.csv",
    )
    p.add_argument(
        "--signing-key",
        metavar="KEY",
        default=None,
        help="MAVLink 2 signing of the HIL link: 64 hex digits or a key file (a file keeps "
        "the key out of process listings); the plant and the vehicle get it, and refuse "
        "unsigned or otherwise signed frames",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def main(args: argparse.Namespace) -> int:
    try:
        mission = load_mission(args.mission, seed=args.seed)
    except MissionError as exc:
        print(f"quadhil run: {exc}", file=sys.stderr)
        return 2
    options = RunOptions(
        out_dir=Path(args.out),
        link=args.link,
        realtime=args.realtime,
        plant_url=args.plant,
        vehicle_url=args.vehicle,
        hil_url=args.hil,
        serial_device=args.serial_device,
        baud=args.baud,
        gcs_url=args.gcs or None,
        progress=None if args.quiet else sys.stderr,
        vehicle_program=args.vehicle_program,
        autopilot=args.autopilot,
        ardupilot_build=args.ardupilot_build,
        px4_build=args.px4_build,
        logs=args.logs,
        plots=not args.no_plots,
        signing_key=args.signing_key,
    )
    previous = signal.signal(signal.SIGTERM, _interrupt)  # stop as Ctrl-C does: logs kept
    try:
        if args.vehicle_program == "firmware-qemu":
            from missions.qemu_vehicle import run_on_qemu

            result = run_on_qemu(mission, options)
        else:
            result = run_mission(mission, options)
    except MissionError as exc:
        print(f"quadhil run: {exc}", file=sys.stderr)
        return 2
    except RunError as exc:
        print(f"quadhil run: {exc}", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(f"{result.out_dir}/telemetry.csv  ({result.metrics['ticks']} ticks)")
    print(f"{result.out_dir}/metrics.json")
    for path in result.plots:
        print(path)
    sys.stdout.flush()
    print(f"quadhil run: {mission.name}: {result.verdict.line()}", file=sys.stderr, flush=True)
    return 0 if result.ok else 1


def _interrupt(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once: the outputs are being written
    raise KeyboardInterrupt

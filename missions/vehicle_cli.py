"""``quadhil vehicle``: the vehicle process, the paper's controller on the HIL link.

    quadhil vehicle --hil tcp:127.0.0.1:4560 --arm --mission missions/data/flight_test_2.toml
    quadhil vehicle --hil udpout:127.0.0.1:14560 --api udpout:127.0.0.1:14540 --log vehicle.csv
    quadhil vehicle --hil /dev/ttyACM0,921600 --estimator truth

The vehicle is a client of the HIL link (PX4 convention: the plant listens on TCP 4560 or
UDP 14560). Disarmed until armed: ``--arm`` arms at start (it flies from its first sensor
frame), otherwise a ground station arms it over ``--api``. ``--mission`` feeds the
mission's controller events to the onboard sequencer and takes its design model, parameters,
estimator, geometry and rate; explicit flags win over the mission's values. Runs until
SIGINT/SIGTERM (or ``--max-wall-s``), writing its logs and summary; the last line is the
flight's verdict (``missions.verdict``): exit status 0 on a clean stop with the HIL link never
lost in flight, 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from controller.core.setup import ESTIMATORS, SetupError, VehicleSetup
from controller.law.params import GEOMETRIES
from hil_bridge.sockets import LOCKSTEP_SPIN_S

DEFAULT_HIL = "tcp:127.0.0.1:4560"


DEFAULT_API = ("udpout:127.0.0.1:14540", "udpout:127.0.0.1:14550")


def api_urls(given: list[str] | None) -> list[str]:
    """The ground links to open: the defaults when none is given, none for ``--api none``."""
    if given is None:
        return list(DEFAULT_API)
    return [u for u in given if u.lower() != "none"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    p = parser
    p.add_argument("--hil", default=DEFAULT_HIL, metavar="URL",
                   help=f"HIL link: tcp:HOST:PORT, udpout:HOST:PORT, udpin:HOST:PORT, "
                        f"tcpin:HOST:PORT or DEVICE,BAUD (default {DEFAULT_HIL})")
    p.add_argument("--estimator", choices=ESTIMATORS, default=None,
                   help="filter: complementary filter on HIL_SENSOR (default); truth: "
                        "HIL_STATE_QUATERNION")
    p.add_argument("--geometry", choices=GEOMETRIES, default=None,
                   help="motor order and spin, must match the plant's (default paper)")
    p.add_argument("--arm", action="store_true", help="arm at start")
    p.add_argument("--mission", default=None, metavar="FILE",
                   help="mission file: design model, [controller] parameters, events")
    p.add_argument("--api", action="append", default=None, metavar="URL",
                   help="ground link for MAVSDK / QGC (repeatable); default "
                        + " and ".join(DEFAULT_API) + " (PX4's API and GCS ports); "
                        "--api none: no ground link")
    p.add_argument("--log", default=None, metavar="vehicle.csv", help="write the tick log")
    p.add_argument("--truth-log", default=None, metavar="plant.csv",
                   help="log the plant as HIL_STATE_QUATERNION shows it (asked for at the tick "
                        "rate), in the plant log's columns: for plants that are not ours")
    p.add_argument("--tlog", default=None, metavar="flight.tlog",
                   help="write every frame of the HIL link (MAVLink tlog)")
    p.add_argument("--api-tlog", default=None, metavar="ground.tlog",
                   help="write every frame of the ground links (MAVLink tlog, stamped with "
                        "the simulation time like --tlog)")
    p.add_argument("--duration-s", type=float, default=None,
                   help="stop after this much mission time (from the first armed tick)")
    p.add_argument("--rate-hz", type=int, default=None,
                   help="tick rate of the plant's HIL_SENSOR (default 1000)")
    p.add_argument("--signing-key", default=None, metavar="KEY",
                   help="MAVLink 2 signing of the HIL link: 64 hex digits or a key file")
    p.add_argument("--spin-us", type=float, default=LOCKSTEP_SPIN_S * 1e6,
                   help="UDP/TCP: poll for each sensor frame this long before sleeping (saves "
                        "the wake-up of a sleeping process in lockstep; adapts to a plant in "
                        f"real time; 0: never; default {LOCKSTEP_SPIN_S * 1e6:g})")
    p.add_argument("--link-timeout-s", type=float, default=1.0,
                   help="disarm when no HIL_SENSOR came for this long (default 1)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="set a parameter of the table (repeatable), e.g. ADAPTIVE=1")
    p.add_argument("--max-wall-s", type=float, default=None,
                   help="stop after this much wall time (batch runs)")
    p.add_argument("--summary-json", default=None, metavar="FILE",
                   help="at exit, write ticks, link losses, the HIL link counters and the "
                        "process's peak resident memory as JSON")


def build_setup(args: argparse.Namespace) -> VehicleSetup:
    """The VehicleSetup of the mission (if any) with the command-line overrides."""
    if args.mission:
        from missions.mission_file import load_mission

        setup = load_mission(args.mission).vehicle_setup()
    else:
        setup = VehicleSetup()
    changes = {}
    if args.estimator is not None:
        changes["estimator"] = args.estimator
    if args.geometry is not None:
        changes["geometry"] = args.geometry
    if args.rate_hz is not None:
        changes["rate_hz"] = args.rate_hz
    if args.param:
        overrides = dict(setup.param_overrides)
        for item in args.param:
            name, sep, value = item.partition("=")
            if not sep or not name:
                raise SetupError(f"--param {item!r}: expected NAME=VALUE")
            try:
                overrides[name.strip()] = float(value)
            except ValueError:
                raise SetupError(f"--param {item!r}: {value!r} is not a number") from None
        changes["param_overrides"] = overrides
    return replace(setup, **changes) if changes else setup


def main(args: argparse.Namespace) -> int:
    from controller.vehicle.process import Vehicle, install_signal_handlers
    from missions.verdict import vehicle_verdict

    try:
        setup = build_setup(args)
    except (ValueError, OSError) as exc:
        print(f"quadhil vehicle: {exc}", file=sys.stderr)
        return 2
    try:
        vehicle = Vehicle(setup, args.hil, api_urls=api_urls(args.api), arm=args.arm,
                          log_path=args.log,
                          signing_key=args.signing_key, link_timeout_s=args.link_timeout_s,
                          spin_s=args.spin_us * 1e-6, truth_log_path=args.truth_log,
                          tlog_path=args.tlog, duration_s=args.duration_s,
                          api_tlog_path=args.api_tlog)
    except (ValueError, OSError) as exc:
        print(f"quadhil vehicle: {exc}", file=sys.stderr)
        return 2
    with vehicle:
        install_signal_handlers(vehicle)
        rc = vehicle.run(max_wall_s=args.max_wall_s)
        c = vehicle.core.counters
        vehicle.say(f"stopped: {c.ticks} ticks, {vehicle.links_lost} link losses, "
                    f"{c.bad_sensor_frames} bad sensor frames")
        counters = vehicle.link.counters.snapshot() if vehicle.link is not None else None
        if counters is not None:
            vehicle.say(counters.format(args.hil))
        ground = vehicle.ground.counters if vehicle.ground is not None else None
    verdict = vehicle_verdict(vehicle)
    if args.summary_json:  # after the close: the tick log has been written
        _write_summary(args.summary_json, vehicle, counters, ground, verdict)
    vehicle.say(f"flight {verdict.line()}")
    return rc if rc or verdict.ok else 1


def _write_summary(path: str, vehicle, counters, ground=None, verdict=None) -> None:
    """``--summary-json``: ticks, link losses, bad frames, HIL link counters, the ground
    link's counters, the verdict (``missions.verdict.vehicle_verdict``) and the peak resident
    memory of this process (``hil_bridge.peak_rss``); NaN becomes null."""
    import dataclasses
    import json
    import math

    from hil_bridge.peak_rss import peak_rss_mb

    c = vehicle.core.counters
    doc = {"ticks": c.ticks, "links_lost": vehicle.links_lost,
           "bad_sensor_frames": c.bad_sensor_frames,
           "counters": counters.as_dict() if counters is not None else None,
           "ground": dataclasses.asdict(ground) if ground is not None else None,
           "verdict": verdict.as_dict() if verdict is not None else None,
           "peak_rss_mb": peak_rss_mb()}

    def clean(value):
        if isinstance(value, float):
            return value if math.isfinite(value) else None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        return value

    with open(path, "w", encoding="utf-8") as f:
        json.dump(clean(doc), f, indent=2)
        f.write("\n")

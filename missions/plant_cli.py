"""``quadhil plant``: the simulator process, a PyBullet quadrotor serving the HIL link.

    quadhil plant --hil tcpin:127.0.0.1:4560 --mission missions/data/flight_test_2.toml
    quadhil plant --px4                       # for a PX4 SITL (none_iris): TCP 4560, 250 Hz,
                                              # px4 policy, quad-X order, ground start

The plant is the server of the link (PX4 convention) and the clock master. Command-line
values override the mission file's (its setup, ``mode`` and ``policy``; ``--px4`` sets its
four values, explicit flags win over it); without a mission the defaults of DESIGN §5 fly. At the
end it prints how the run ended, the link counters and, last, the flight's verdict
(``missions.verdict``: ok, lost control, link lost, aborted). Exit status 0 only when the
verdict is ok (mission duration reached, or the peer left when no duration was set, with no
link loss and no fall); 1 otherwise; 130 / 143 after SIGINT / SIGTERM, which end the run with
its logs and ``--summary-json`` written.
"""

from __future__ import annotations

import argparse
import math
import sys

from hil_bridge.sockets import LOCKSTEP_SPIN_S
from plant.model.params import GEOMETRIES
from plant.model.setup import STARTS

DEFAULT_HIL = "tcpin:127.0.0.1:4560"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    p = parser
    p.add_argument("--hil", default=None, metavar="URL",
                   help=f"link to serve: tcpin:HOST:PORT (PX4 dials it), udpin:HOST:PORT, "
                        f"DEVICE,BAUD (serial), udpout:HOST:PORT for PX4's UDP mode "
                        f"(simulator_mavlink -u, where PX4 binds), or json:HOST:PORT for an "
                        f"ArduPilot SITL started with --model JSON:HOST (port 9002; quad-X "
                        f"order, ground start) (default {DEFAULT_HIL})")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default=None,
                   help="lockstep (one tick per reply, default) or realtime (wall clock, "
                        "zero-order hold)")
    p.add_argument("--policy", choices=("strict", "px4"), default=None,
                   help="lockstep wait: strict (a missing reply is an error, default) or px4 "
                        "(hold the last command after --hold-timeout-s)")
    p.add_argument("--rate-hz", type=int, default=None,
                   help="HIL_SENSOR rate (default 1000; 250 for PX4); physics runs at >= 1 kHz")
    p.add_argument("--geometry", choices=GEOMETRIES, default=None,
                   help="motor order and spin: paper (default) or px4_quad_x")
    p.add_argument("--mission", default=None, metavar="FILE",
                   help="mission file (TOML): vehicle, sensors, start, events, duration, seed")
    p.add_argument("--seed", type=int, default=None, help="noise seed (default 0)")
    p.add_argument("--duration-s", type=float, default=None,
                   help="end after this much mission time (default: mission's, else no limit)")
    p.add_argument("--start", choices=STARTS, default=None,
                   help="hover at --start-height-m (default) or rest on the ground")
    p.add_argument("--start-height-m", type=float, default=None, help="hover start height")
    p.add_argument("--physics-substeps", type=int, default=None,
                   help="physics steps per tick (default: enough for 1 kHz physics)")
    p.add_argument("--log", default=None, metavar="plant.csv", help="write the per-tick truth log")
    p.add_argument("--tlog", default=None, metavar="flight.tlog",
                   help="write every frame of the HIL link (MAVLink tlog)")
    p.add_argument("--signing-key", default=None, metavar="KEY",
                   help="MAVLink 2 signing: 64 hex digits or a key file")
    p.add_argument("--reply-timeout-s", type=float, default=2.0,
                   help="strict: wait this long for a reply before stopping (default 2)")
    p.add_argument("--hold-timeout-s", type=float, default=0.01,
                   help="px4: wait this long before holding the last command (default 0.01)")
    p.add_argument("--spin-us", type=float, default=LOCKSTEP_SPIN_S * 1e6,
                   help="lockstep over UDP/TCP: poll for each reply this long before sleeping "
                        "(saves the wake-up of a sleeping process; adapts to slow peers; "
                        f"0: never; default {LOCKSTEP_SPIN_S * 1e6:g})")
    p.add_argument("--boot-timeout-s", type=float, default=120.0,
                   help="give up when no peer or no first reply within this time (default 120)")
    p.add_argument("--peer-timeout-s", type=float, default=1.0,
                   help="UDP server: after this much silence of its peer, another sender of a "
                        "valid HIL frame may become the peer (a restarted vehicle: real time "
                        "resumes, lockstep ends with an error) (default 1)")
    p.add_argument("--vehicle-sysid", type=int, default=1, metavar="ID",
                   help="the MAVLink system id of the vehicle: frames of other systems are "
                        "refused, and only this system can become the peer (default 1, as "
                        "PX4 and our vehicle)")
    p.add_argument("--link-loss-s", type=float, default=0.5,
                   help="realtime: stop the rotors after this much silence (default 0.5)")
    p.add_argument("--allow-serial-over", action="store_true",
                   help="run a serial link whose baud rate cannot carry the traffic (warn "
                        "instead of refusing; e.g. USB CDC-ACM ports ignore the baud)")
    p.add_argument("--px4", action="store_true",
                   help="defaults for a PX4 SITL: --policy px4 --rate-hz 250 "
                        "--geometry px4_quad_x --start ground")
    p.add_argument("--gui", action="store_true", help="show the PyBullet GUI (needs a display)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--summary-json", default=None, metavar="FILE",
                   help="write how the run ended, its times and the link counters as JSON")


def url_is_json(url: str | None) -> bool:
    """True for ArduPilot's JSON link (``json:HOST[:PORT]``, ``plant.process.simulator_json``)."""
    return bool(url) and url.startswith("json:")


def link_choices(args: argparse.Namespace) -> tuple[str, str]:
    """(mode, policy): the flags, else ``--px4``'s policy, else the mission file's, else
    lockstep and strict."""
    mission = None
    if args.mission and (args.mode is None or args.policy is None):
        from missions.mission_file import load_mission

        mission = load_mission(args.mission)
    mode = args.mode or (mission.mode if mission else "lockstep")
    policy = args.policy or ("px4" if args.px4 else mission.policy if mission else "strict")
    return mode, policy


def build_setup(args: argparse.Namespace):
    """The ``PlantSetup`` of the mission (if any) with the command-line overrides."""
    from plant.model.setup import PlantSetup

    if args.mission:
        from missions.mission_file import load_mission

        base = load_mission(args.mission).plant_setup()
    else:
        base = PlantSetup()
    px4 = {"rate_hz": 250, "geometry": "px4_quad_x", "start": "ground"} if args.px4 else {}
    if url_is_json(args.hil):  # ArduCopter: its quad-X order, takes off itself
        from plant.process.ardupilot_json import ARDUPILOT_GEOMETRY

        px4 = {"geometry": ARDUPILOT_GEOMETRY, "start": "ground"}
    over = {
        "rate_hz": args.rate_hz,
        "geometry": args.geometry,
        "seed": args.seed,
        "duration_s": args.duration_s,
        "start": args.start,
        "start_height_m": args.start_height_m,
        "physics_substeps": args.physics_substeps,
    }
    values = {f: getattr(base, f) for f in base.__dataclass_fields__}
    values.update(px4)  # --px4 wins over the mission file, explicit flags over both
    values.update({k: v for k, v in over.items() if v is not None})
    return PlantSetup(**values)


def main(args: argparse.Namespace) -> int:
    from hil_bridge.budget import SerialBudgetError, check_serial_budget
    from hil_bridge.link import MavLink
    from hil_bridge.lockstep import LockstepTimeout
    from hil_bridge.transport import open_transport, parse_url
    from missions.verdict import plant_verdict
    from plant.physics.simulator import Simulator
    from plant.physics.world import WorldError
    from plant.process.plant_run import PlantRunError, print_summary, write_summary_json
    from plant.process.simulator_link import PlantLoop

    if not math.isfinite(args.spin_us) or args.spin_us < 0:
        print(f"quadhil plant: --spin-us = {args.spin_us!r} must be >= 0", file=sys.stderr)
        return 2
    for name in ("reply_timeout_s", "hold_timeout_s", "boot_timeout_s", "link_loss_s",
                 "peer_timeout_s"):
        value = getattr(args, name)
        if not math.isfinite(value) or value <= 0:
            print(f"quadhil plant: --{name.replace('_', '-')} = {value!r} must be > 0",
                  file=sys.stderr)
            return 2
    try:
        setup = build_setup(args)
        mode, policy = link_choices(args)
    except (ValueError, TypeError, OSError) as exc:
        print(f"quadhil plant: {exc}", file=sys.stderr)
        return 2
    if url_is_json(args.hil):
        return _serve_json(args, setup, args.hil)
    url = args.hil or DEFAULT_HIL
    if mode == "lockstep" and policy == "px4" and setup.rate_hz > 1000:
        print("quadhil plant: note: PX4 expects 250 Hz sensor data", file=sys.stderr)
    try:
        spec = parse_url(url)
    except ValueError as exc:
        print(f"quadhil plant: --hil {url!r}: {exc}", file=sys.stderr)
        return 2
    if spec.scheme == "serial":
        s = setup.sensors
        try:
            budget = check_serial_budget(
                spec.baud, setup.rate_hz, allow_over=args.allow_serial_over,
                gps_rate_hz=s.gps_rate_hz, truth_rate_hz=s.ground_truth_rate_hz,
                signed=args.signing_key is not None,
            )
            print(budget.format(), file=sys.stderr, flush=True)
        except SerialBudgetError as exc:
            print(f"quadhil plant: --hil {url!r}: {exc}\n(lower --rate-hz, raise the baud "
                  "rate, or pass --allow-serial-over)", file=sys.stderr)
            return 2
    try:
        transport = open_transport(
            url, **({"peer_timeout_s": args.peer_timeout_s} if spec.scheme == "udpin" else {}))
    except (ValueError, OSError) as exc:
        print(f"quadhil plant: cannot open --hil {url!r}: {exc}", file=sys.stderr)
        return 2
    try:
        link = MavLink(transport, system_id=1, component_id=200, signing=args.signing_key,
                       tlog_path=args.tlog, peer_system_id=args.vehicle_sysid)
    except (ValueError, OSError) as exc:
        transport.close()
        print(f"quadhil plant: {exc}", file=sys.stderr)
        return 2
    sim = None
    loop = None
    verdict = None
    result = None
    status = 1
    restore = _stop_on_sigterm()
    try:
        sim = Simulator(setup, gui=args.gui)
        loop = PlantLoop(
            sim, link, mode=mode, policy=policy, reply_timeout_s=args.reply_timeout_s,
            hold_timeout_s=args.hold_timeout_s, boot_timeout_s=args.boot_timeout_s,
            link_loss_s=args.link_loss_s, log_path=args.log,
            progress=None if args.quiet else sys.stderr, spin_s=args.spin_us * 1e-6,
        )
        if not args.quiet:
            print(
                f"plant: {mode} ({policy}) on {url}, {setup.rate_hz} Hz x "
                f"{setup.substeps} physics steps, geometry {setup.geometry}, start "
                f"{setup.start}, seed {setup.seed}, duration "
                + (f"{setup.duration_s} s" if setup.duration_s else "unlimited"),
                file=sys.stderr, flush=True,
            )
        result = loop.run()
        verdict = plant_verdict(result)
    except (LockstepTimeout, PlantRunError, WorldError) as exc:
        print(f"quadhil plant: {exc}", file=sys.stderr)
        if loop is not None:
            loop.close_log()
            result = loop.result("error")
            first = str(exc).splitlines()[0].removeprefix("plant: ")
            if loop.end.booted or result.flight_ticks:
                verdict = plant_verdict(result, link_lost=first)
            else:
                verdict = plant_verdict(result, aborted=first)
    except (KeyboardInterrupt, _Stopped) as exc:
        status = 143 if isinstance(exc, _Stopped) else 130
        if loop is not None:
            loop.close_log()
            result = loop.result("interrupted")
            verdict = plant_verdict(
                result, aborted="stopped by SIGTERM" if status == 143 else "interrupted (SIGINT)")
    finally:
        restore()
        if sim is not None:
            sim.close()
        link.close()
    if result is not None:
        print_summary(result, url)
        if args.summary_json:
            write_summary_json(result, args.summary_json, verdict)
    if verdict is not None:
        print(f"quadhil plant: flight {verdict.line()}", file=sys.stderr, flush=True)
        if verdict.ok:
            status = 0
        elif status == 1 or verdict.status != "aborted":
            status = 1
    return status


def _serve_json(args, setup, url: str) -> int:
    """``quadhil plant --hil json:HOST[:PORT]``: serve one ArduPilot SITL; exit status 0
    when the run ended as planned."""
    from missions.verdict import plant_verdict
    from plant.physics.simulator import Simulator
    from plant.physics.world import WorldError
    from plant.process.plant_run import PlantRunError, print_summary, write_summary_json
    from plant.process.simulator_json import JsonPlantLoop, parse_json_url

    try:
        host, port = parse_json_url(url)
    except ValueError as exc:
        print(f"quadhil plant: --hil {exc}", file=sys.stderr)
        return 2
    sim = Simulator(setup, gui=args.gui)
    try:
        loop = JsonPlantLoop(sim, host, port, boot_timeout_s=args.boot_timeout_s,
                             log_path=args.log, progress=None if args.quiet else sys.stderr)
    except OSError as exc:
        sim.close()
        print(f"quadhil plant: cannot listen on {url!r}: {exc}", file=sys.stderr)
        return 2
    try:
        if not args.quiet:
            print(f"plant: ArduPilot JSON on {loop.url}, {setup.rate_hz} Hz x "
                  f"{setup.substeps} physics steps, geometry {setup.geometry}, start "
                  f"{setup.start}, seed {setup.seed}, duration "
                  + (f"{setup.duration_s} s" if setup.duration_s else "unlimited"),
                  file=sys.stderr, flush=True)
        result = loop.run()
        print_summary(result, loop.url)
        if args.summary_json:
            write_summary_json(result, args.summary_json, plant_verdict(result))
        ok = result.ended in ("duration", "stopped") or (
            result.ended == "peer_lost" and setup.duration_s is None)
        return 0 if ok else 1
    except (PlantRunError, WorldError) as exc:
        print(f"quadhil plant: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        loop.close_log()
        print_summary(loop.result("interrupted"), loop.url)
        raise
    finally:
        loop.close()
        sim.close()


class _Stopped(Exception):
    """SIGTERM: end the run as Ctrl-C does, logs and summary written."""


def _stop_on_sigterm():
    """Make SIGTERM raise ``_Stopped`` (once: a second one while the logs are written is
    ignored); returns a function restoring the previous handler."""
    import signal

    def handler(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise _Stopped()

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (tests calling main from a thread)
        return lambda: None
    return lambda: signal.signal(signal.SIGTERM, previous)

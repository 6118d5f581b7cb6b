"""``python -m hil_bridge.cli`` (and ``quadhil link`` once registered): link utilities.

    python -m hil_bridge.cli budget --baud 921600 --rate-hz 800 [--gps-hz 10] [--truth-hz 50]
    python -m hil_bridge.cli url /dev/ttyACM0,921600

``budget`` prints the serial budget and exits 0 when it fits, 1 when it does not (the
message names the highest sensor rate that fits); ``--allow-over`` makes that a warning
and exit 0. ``url`` parses a connection string and prints what it names, or the accepted
forms (exit 2).
"""

from __future__ import annotations

import argparse
import sys
import warnings

from hil_bridge.budget import SerialBudgetError, check_serial_budget
from hil_bridge.transport import parse_url


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True)
    b = sub.add_parser("budget", help="serial budget of the HIL traffic at a baud rate")
    b.add_argument("--baud", type=int, required=True)
    b.add_argument("--rate-hz", type=float, required=True, help="HIL_SENSOR rate (lockstep)")
    b.add_argument("--gps-hz", type=float, default=0.0)
    b.add_argument("--truth-hz", type=float, default=0.0, help="HIL_STATE_QUATERNION rate")
    b.add_argument("--signed", action="store_true", help="MAVLink 2 signing (+13 B a frame)")
    b.add_argument("--limit", type=float, default=0.9, help="largest share of the line")
    b.add_argument("--allow-over", action="store_true", help="warn instead of refusing")
    u = sub.add_parser("url", help="parse a link connection string")
    u.add_argument("url")


def main(args: argparse.Namespace) -> int:
    if args.action == "url":
        try:
            spec = parse_url(args.url)
        except ValueError as exc:
            print(exc, file=sys.stderr)
            return 2
        print(spec)
        return 0
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            budget = check_serial_budget(
                args.baud,
                args.rate_hz,
                allow_over=args.allow_over,
                gps_rate_hz=args.gps_hz,
                truth_rate_hz=args.truth_hz,
                signed=args.signed,
                limit=args.limit,
            )
    except SerialBudgetError as exc:
        print(f"refused: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f"bad budget input: {exc}", file=sys.stderr)
        return 2
    print(budget.format())
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser(prog="python -m hil_bridge.cli", description=__doc__.split("\n")[0])
    add_arguments(p)
    sys.exit(main(p.parse_args()))

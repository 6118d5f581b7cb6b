"""``quadhil campaign FILE --out DIR``: fly a robustness campaign and write its report.

Local by default (one process per core, ``--jobs``); ``--scheduler tcp://HOST:PORT`` flies it
on a Dask cluster. The same command on the same folder resumes an interrupted campaign,
flying only the flights missing from ``DIR/flights.csv``.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

from missions.campaign_file import CampaignError, load_campaign, shipped_campaigns


def add_arguments(parser: argparse.ArgumentParser) -> None:
    p = parser
    p.add_argument(
        "campaign",
        metavar="FILE",
        help="campaign file, or a shipped campaign: " + ", ".join(shipped_campaigns()),
    )
    p.add_argument(
        "--out", required=True, metavar="DIR", help="output folder (resumed if it exists)"
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        default=None,
        help="fly on this Dask scheduler's workers (default: this machine)",
    )
    p.add_argument("--jobs", type=int, default=None, help="local processes (default: one per core)")
    p.add_argument("--samples", type=int, default=None, help="override [campaign] samples")
    p.add_argument(
        "--report-only", action="store_true", help="write the report of DIR, fly nothing"
    )
    p.add_argument("--quiet", action="store_true", help="no progress line")


def _sigterm_as_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def main(args: argparse.Namespace) -> int:
    from missions.campaign_engine import CampaignRunError, run_campaign
    from missions.campaign_pools import DaskEngine, LocalEngine
    from missions.campaign_report import write_report

    progress = None if args.quiet else sys.stderr
    out = Path(args.out)
    try:
        campaign = load_campaign(args.campaign, samples=args.samples)
    except CampaignError as exc:
        print(f"quadhil campaign: {exc}", file=sys.stderr)
        return 2
    run = None
    if not args.report_only:
        engine = DaskEngine(args.scheduler) if args.scheduler else LocalEngine(args.jobs)
        signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
        try:
            run = run_campaign(campaign, out, engine, progress)
        except CampaignError as exc:
            print(f"quadhil campaign: {exc}", file=sys.stderr)
            return 2
        except CampaignRunError as exc:
            print(
                f"quadhil campaign: {exc}; the finished flights are in {out}; the same "
                "command resumes",
                file=sys.stderr,
            )
            return 1
        except KeyboardInterrupt:
            print(
                f"quadhil campaign: interrupted; the finished flights are in "
                f"{out / 'flights.csv'}; the same command resumes",
                file=sys.stderr,
            )
            return 130
        if not run.complete:
            print(
                "quadhil campaign: not every flight came back; rerun to fly the rest",
                file=sys.stderr,
            )
            return 1
    try:
        report = write_report(campaign, out, run)
    except CampaignError as exc:
        print(f"quadhil campaign: {exc}", file=sys.stderr)
        return 2
    print((out / "report.md").read_text(encoding="utf-8"))
    if run is not None and progress is not None:
        print(json.dumps(report["throughput"]), file=progress)
    return 0

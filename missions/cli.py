"""The ``quadhil`` command line: ``quadhil demo | run | plot | plant | vehicle | bench |
evaluate | campaign | link``.

Each subcommand lives in the package that owns it and exposes ``add_arguments(parser)`` and
``main(args) -> int``. Only the chosen subcommand is imported, so ``quadhil vehicle`` does not
load PyBullet and ``quadhil --help`` is instant.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("missions.demo", "fly the paper's two flight tests over UDP and print the tables"),
    "run": ("missions.run_cli", "fly one mission file and write logs, metrics and plots"),
    "plant": ("missions.plant_cli", "the simulator process: PyBullet plant serving the HIL link"),
    "vehicle": ("missions.vehicle_cli", "the vehicle process: the controller on the HIL link"),
    "plot": ("missions.plot_process", "draw a run folder's plots/*.png from its telemetry"),
    "bench": ("missions.bench", "speed figures, each beside its reference measured in the run"),
    "evaluate": ("missions.evaluate", "scenario matrix flown by each control law; scorecard"),
    "campaign": ("missions.campaign_cli", "thousands of randomized flights, local or on Dask"),
    "link": ("hil_bridge.cli", "link utilities: serial budget, connection-string check"),
}


def _top_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="quadhil",
        description="HIL/SITL rig for the adaptive quaternion attitude controller "
        "(Mihailescu-Stoica et al.), speaking PX4's simulator protocol.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_module, help_text) in SUBCOMMANDS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    top = _top_parser()
    if not argv or argv[0] not in SUBCOMMANDS:
        if argv and argv[0] not in ("-h", "--help"):
            top.print_usage(sys.stderr)
            print(
                f"quadhil: unknown command {argv[0]!r}; one of: {', '.join(SUBCOMMANDS)}",
                file=sys.stderr,
            )
            return 2
        top.print_help()
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    module_name, help_text = SUBCOMMANDS[name]
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"quadhil {name}", description=help_text)
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    try:
        return int(module.main(args) or 0)
    except KeyboardInterrupt:
        print(f"quadhil {name}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

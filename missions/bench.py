"""``quadhil bench``: every speed figure of the rig in one run, each beside its reference.

Each package contributes ``<package>.bench.run(quick: bool) -> dict[str, float]``; this
module runs them in order, prints a table and, with ``--json``, one JSON object with every
key. Figures are measured side by side in the same run because these machines are noisy; two
references measured at the start and at the end of the run (``missions.bench_run``: pymavlink's
pack + parse, a pure-Python loop; the faster of the two measurements) divide every ``*_us``
figure (``<key>_per_pymavlink``, ``<key>_per_pyloop``), the ratios to compare across machines.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time

PARTS: tuple[tuple[str, str], ...] = (
    ("bridge", "hil_bridge.bench"),
    ("plant", "plant.bench"),
    ("controller", "controller.bench"),
    ("firmware", "missions.bench_firmware"),
    ("sitl", "missions.bench_sitl"),
    ("run", "missions.bench_run"),
    ("campaign", "missions.bench_campaign"),
    ("firmware_qemu", "missions.bench_qemu"),
    ("px4", "missions.bench_px4"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (for a smoke test)")
    parser.add_argument(
        "--only",
        choices=[name for name, _ in PARTS],
        action="append",
        help="run only this part (repeatable)",
    )


def main(args: argparse.Namespace) -> int:
    from missions.bench_run import per_reference, references

    refs = references(args.quick)  # the in-run references every *_us figure is divided by
    figures: dict[str, float] = dict(refs)
    failed: list[str] = []
    for name, module_name in PARTS:
        if args.only and name not in args.only:
            continue
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name == module_name:
                print(f"bench: part {name!r} not available ({module_name})", file=sys.stderr)
                continue
            raise
        t0 = time.perf_counter()
        print(f"bench: {name} ...", file=sys.stderr, flush=True)
        try:
            part = module.run(quick=args.quick)
        except Exception as exc:  # a failed part is reported, the others still run
            print(f"bench: part {name} failed: {exc!r}", file=sys.stderr)
            failed.append(name)
            continue
        print(f"bench: {name} done in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        figures.update(part)
    after = references(args.quick)  # again at the end: the machine's drift during the run
    refs = {key: min(refs[key], after[key]) for key in refs}
    figures.update(refs)
    figures.update(per_reference(figures, refs))
    if args.json:
        print(json.dumps(figures, indent=2, sort_keys=True))
    else:
        width = max((len(k) for k in figures), default=10)
        for key, value in figures.items():
            print(f"{key:<{width}}  {value:12.3f}")
    return 1 if failed else 0

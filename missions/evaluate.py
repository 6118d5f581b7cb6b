"""``quadhil evaluate``: a scenario matrix flown by each control law, and its scorecard.

Every scenario is one mission with a fixed seed, flown in lockstep over the in-memory link by:

* ``paper`` — the paper's law with the adaptive augmentation on from the start;
* ``paper-baseline`` — the paper's baseline (24) alone (adaptation off);
* ``px4`` — PX4's cascade (tilt-prioritized attitude P + rate PID), PX4's default gains;
* ``lee`` — Lee, Leok and McClamroch's geometric SO(3) law at the paper's bandwidth;
* ``px4-sitl`` (``--laws``, with a PX4 build) — the real PX4: its attitude and rate
  controllers (and EKF2) fly the same command q_c, sent as offboard attitude set points at
  PX4's own 250 Hz (``missions.px4_run``: PX4 takes off to 1.5 m itself, the scenario's
  mission time starts in offboard; the thrust comes from our height hold on the true
  height, PX4 has no altitude control in offboard attitude).
* ``ardupilot-sitl`` — the real ArduCopter SITL (its EKF, its attitude controller) on the
  plant over ArduPilot's JSON link, when a build is given (``--ardupilot-build`` or
  $ARDUPILOT_SITL_BUILD): it takes off to the hover height, the scenario's events and pulses
  run from ``missions.ardupilot_flight.TAKEOFF_S`` after arming (the same mission times), the
  pulses flown as GUIDED attitude targets; its q_c is ArduCopter's own attitude target.

The in-memory laws share the estimator (complementary filter), the trajectory generator, the
prioritized allocation and the height hold, and track the same command q_c. The flight: hover, the
scenario's event at 1 s (payload, disturbance), then four alternating 20° roll pulses of
0.35 s from 4 s. The scorecard (Markdown and JSON) gives, per scenario and law, the attitude
error against q_c (RMS and max over the pulse windows, degrees), rise time and overshoot of the
roll steps, the steady tilt before the pulses (payload / disturbance offset) and the share of
ticks with a saturated rotor; all measured on the plant's true attitude. Nothing in it depends
on the machine's speed, so two runs give the same scorecard.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from missions.evaluate_matrix import (
    ALL_LAWS,
    AUTOPILOT_LAWS,
    DEFAULT_LAWS,
    FLIGHT_S,
    LAWS,
    PULSES_T_S,
    SCENARIOS,
    Scenario,
    mission_text,
)


def _fly_cell(
    scenario_name: str, label: str, out_dir: str, builds: dict[str, str] | None = None
) -> dict[str, Any]:
    """Worker: fly one cell (in memory, or a real autopilot's SITL for the labels of
    ``AUTOPILOT_LAWS``, its build from ``builds``); returns its scorecard entry (no
    wall-clock figures)."""
    from missions.metrics import _window, tilt_error_deg
    from missions.mission_file import parse_mission
    from missions.runner import RunOptions, run_mission

    scenario = next(s for s in SCENARIOS if s.name == scenario_name)
    autopilot = AUTOPILOT_LAWS.get(label)
    if autopilot is None:
        law, adaptive = next((lw, a) for lab, lw, a in LAWS if lab == label)
    else:
        law, adaptive = "paper", False  # not flown: the autopilot's own controller flies
    mission = parse_mission(
        mission_text(scenario, law, adaptive), source=f"{scenario_name}-{label}.toml"
    )
    options = RunOptions(out_dir=Path(out_dir), progress=None, plots=False)
    if autopilot is not None:
        name, build_field = autopilot
        options = replace(options, autopilot=name, **{build_field: (builds or {})[label]})
    result = run_mission(mission, options)
    tel = result.telemetry
    sl = _window(tel.t_s, PULSES_T_S - 1.0, PULSES_T_S)
    hover_tilt = float(tilt_error_deg(tel)[sl].mean())
    return score(result.metrics, hover_tilt)


def score(m: dict[str, Any], hover_tilt_deg: float) -> dict[str, Any]:
    """The scorecard entry of one flight's metrics (worst pulse, worst step)."""
    pulses = m["pulses"]
    steps = m["steps"]
    rises = [s["rise_time_s"] for s in steps]
    return {
        "rms_err_deg": max(p["rms_vs_cmd_deg"] for p in pulses),
        "max_err_deg": max(p["max_vs_cmd_deg"] for p in pulses),
        "mean_rms_err_deg": sum(p["rms_vs_cmd_deg"] for p in pulses) / len(pulses),
        "rise_time_s": None if any(r is None for r in rises) else max(rises),
        "overshoot_pct": max(s["overshoot_pct"] for s in steps),
        "hover_tilt_deg": hover_tilt_deg,
        "saturation_pct": m.get("rotor_saturation_pct"),
        "flight_rms_err_deg": m["tracking"]["all"]["rms_vs_cmd_deg"],
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--jobs", type=int, default=2, help="parallel flights (default 2)")
    parser.add_argument(
        "--out",
        default="runs/evaluate",
        metavar="DIR",
        help="output folder (default runs/evaluate)",
    )
    parser.add_argument(
        "--only",
        action="append",
        metavar="SCENARIO",
        choices=[s.name for s in SCENARIOS],
        help="fly only this scenario",
    )
    parser.add_argument(
        "--laws",
        default=None,
        metavar="LAW,...",
        help=f"laws to fly, comma-separated, from {', '.join(ALL_LAWS)} (default "
        f"{','.join(DEFAULT_LAWS)}, plus ardupilot-sitl when an ArduPilot build is given; "
        "px4-sitl needs --px4-build)",
    )
    parser.add_argument(
        "--px4-build",
        metavar="DIR",
        default=os.environ.get("PX4_SITL_BUILD"),
        help="PX4 SITL build for px4-sitl (bin/px4, etc/; default $PX4_SITL_BUILD)",
    )
    parser.add_argument(
        "--ardupilot-build",
        metavar="DIR",
        default=None,
        help="ArduCopter SITL build for ardupilot-sitl (default $ARDUPILOT_SITL_BUILD; "
        "given and no --laws: ardupilot-sitl is flown too)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def parse_laws(text: str) -> list[str]:
    """The ``--laws`` list; ValueError names an unknown law."""
    laws = [w.strip() for w in text.split(",") if w.strip()]
    bad = [w for w in laws if w not in ALL_LAWS]
    if bad or not laws:
        raise ValueError(f"--laws {text!r}: unknown {bad}; allowed: {', '.join(ALL_LAWS)}")
    return list(dict.fromkeys(laws))


def run_matrix(
    out: Path,
    jobs: int,
    only: list[str] | None = None,
    progress: Any = sys.stderr,
    laws: list[str] | None = None,
    builds: dict[str, str] | None = None,
) -> dict[str, Any]:
    """Fly the matrix; returns the scorecard (also written as scorecard.json / .md).

    laws : labels to fly (default: the in-memory laws, plus every ``AUTOPILOT_LAWS`` label
        that has a build in ``builds``); builds : label of ``AUTOPILOT_LAWS`` -> its SITL
        build."""
    builds = dict(builds or {})
    if laws is None:
        laws = [*DEFAULT_LAWS, *(lab for lab in AUTOPILOT_LAWS if lab in builds)]
    laws = list(laws)
    missing = [lab for lab in laws if lab in AUTOPILOT_LAWS and lab not in builds]
    if missing:
        raise ValueError(f"{', '.join(missing)}: no SITL build given")
    scenarios = [s for s in SCENARIOS if not only or s.name in only]
    cells = [(s.name, label) for s in scenarios for label in laws]
    results: dict[tuple[str, str], dict[str, Any]] = {}
    t0 = time.perf_counter()
    ctx = get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, jobs), mp_context=ctx) as pool:
        futures = {
            pool.submit(_fly_cell, s, lab, str(out / s / lab), builds): (s, lab)
            for s, lab in cells
        }
        for k, fut in enumerate(as_completed(futures), 1):
            key = futures[fut]
            results[key] = fut.result()
            if progress is not None:
                print(
                    f"evaluate: {k}/{len(cells)} {key[0]} / {key[1]} "
                    f"({time.perf_counter() - t0:.0f} s)",
                    file=progress,
                    flush=True,
                )
    card = {
        "flight": {
            "duration_s": FLIGHT_S,
            "pulses": "4 x 20 deg, 0.35 s, gaps 0.8 s, from 4 s",
            "link": "memory (lockstep)"
            + ("; px4-sitl: TCP lockstep to the real PX4 at 250 Hz, its EKF2, thrust from "
               "our height hold" if "px4-sitl" in laws else ""),
            "estimator": "complementary filter",
            "attitude": "true (plant)",
        },
        "laws": laws,
        "scenarios": [
            {
                "name": s.name,
                "title": s.title,
                "mismatch": s.mismatch,
                "seed": s.seed,
                "results": {lab: results[(s.name, lab)] for lab in laws},
            }
            for s in scenarios
        ],
    }
    (out / "scorecard.json").write_text(json.dumps(card, indent=2) + "\n", encoding="utf-8")
    (out / "scorecard.md").write_text(scorecard_markdown(card), encoding="utf-8")
    for s in scenarios:
        comparison_plot(out, s, laws)
    return card


def _f(v: Any, fmt: str) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


COLUMNS = (
    ("pulse err RMS [deg]", "rms_err_deg", "{:.2f}"),
    ("pulse err max [deg]", "max_err_deg", "{:.2f}"),
    ("rise [s]", "rise_time_s", "{:.3f}"),
    ("overshoot [%]", "overshoot_pct", "{:.1f}"),
    ("hover tilt [deg]", "hover_tilt_deg", "{:.2f}"),
    ("rotor sat. [%]", "saturation_pct", "{:.1f}"),
)


def scorecard_markdown(card: dict[str, Any]) -> str:
    lines = [
        "# Scorecard",
        "",
        f"Flight: {card['flight']['pulses']}, {card['flight']['duration_s']} s, "
        f"{card['flight']['link']}, {card['flight']['estimator']} in the loop; errors on the "
        "plant's true attitude against the trajectory generator's command q_c. Pulse error: "
        "the worst pulse window (0.7 s from each pulse start); rise: worst 90 % rise time; "
        "overshoot: worst step; hover tilt: mean tilt against the reference over 3-4 s (the "
        "steady offset of a payload or disturbance, just before the pulses); rotor sat.: "
        "share of ticks with a rotor at full command.",
        "",
    ]
    for sc in card["scenarios"]:
        lines.append(
            f"## {sc['name']}: {sc['title']}" + (" (model mismatch)" if sc["mismatch"] else "")
        )
        lines.append("")
        lines.append("| law | " + " | ".join(c[0] for c in COLUMNS) + " |")
        lines.append("|---|" + "---:|" * len(COLUMNS))
        for law in card["laws"]:
            r = sc["results"][law]
            lines.append(
                f"| {law} | " + " | ".join(_f(r.get(k), fmt) for _, k, fmt in COLUMNS) + " |"
            )
        lines.append("")
    return "\n".join(lines)


def comparison_plot(out: Path, scenario: Scenario, laws: list[str] | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from missions.attitude_arrays import angle_between_deg
    from missions.metrics import Telemetry, tilt_error_deg

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    colors = {
        "paper": "tab:blue",
        "paper-baseline": "tab:cyan",
        "px4": "tab:orange",
        "lee": "tab:green",
        "px4-sitl": "tab:red",
        "ardupilot-sitl": "tab:purple",
    }
    for k, label in enumerate(laws or DEFAULT_LAWS):
        tel = Telemetry.from_csv(out / scenario.name / label / "telemetry.parquet")
        t = tel.t_s
        if k == 0:
            axes[0].plot(t, tel.column("ref_roll_deg"), color="0.6", lw=1.0, label="reference")
        style = "--" if label == "lee" else "-"  # lee flies like paper-baseline: dashed on top
        axes[0].plot(
            t, tel.column("true_roll_deg"), color=colors.get(label), lw=1.0, ls=style, label=label
        )
        axes[1].plot(
            t,
            angle_between_deg(tel.quat("true_"), tel.quat("cmd_")),
            color=colors.get(label),
            lw=1.0,
            label=label,
        )
        axes[2].plot(t, tilt_error_deg(tel), color=colors.get(label), lw=1.0, label=label)
    axes[0].set_ylabel("roll [deg]")
    axes[1].set_ylabel("error vs q_c [deg]")
    axes[2].set_ylabel("tilt vs q_r [deg]")
    axes[2].set_xlabel("mission time [s]")
    axes[0].set_title(f"{scenario.name}: {scenario.title}")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8, ncol=5)
    fig.tight_layout()
    path = out / f"{scenario.name}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    builds = {}
    ardupilot = args.ardupilot_build or os.environ.get("ARDUPILOT_SITL_BUILD")
    if ardupilot:
        from missions.ardupilot_sitl import SitlError, find_build

        try:
            builds["ardupilot-sitl"] = str(find_build(ardupilot).root)
        except SitlError as exc:
            print(f"quadhil evaluate: {exc}", file=sys.stderr)
            return 2
    try:
        laws = parse_laws(args.laws) if args.laws else None
    except ValueError as exc:
        print(f"quadhil evaluate: {exc}", file=sys.stderr)
        return 2
    if args.px4_build:
        builds["px4-sitl"] = args.px4_build
    try:
        card = run_matrix(out, args.jobs, args.only, None if args.quiet else sys.stderr,
                          laws=laws, builds=builds)
    except Exception as exc:  # a failed flight names itself in the message
        print(f"quadhil evaluate: {exc}", file=sys.stderr)
        return 1
    print(scorecard_markdown(card))
    print(
        f"evaluate: {len(card['scenarios'])} scenarios x {len(card['laws'])} laws in "
        f"{time.perf_counter() - t0:.0f} s with {args.jobs} jobs; {out}/scorecard.md, "
        f"{out}/scorecard.json, {out}/<scenario>.png"
    )
    return 0

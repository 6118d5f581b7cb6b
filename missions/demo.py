"""``quadhil demo``: the paper's two flight tests, flown over UDP in lockstep, with a table each.

Flight test 1 (paper Fig. 4, 5): roughly estimated design parameters; roll pulses with the
baseline alone, then with the adaptive augmentation switched on. Flight test 2 (Fig. 6, 7): an
80 g eccentric payload; the baseline holds an offset, the adaptation removes it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from missions.metrics import summarize_steps
from missions.mission_file import LINKS, MissionError, load_mission


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out",
        default="runs",
        metavar="DIR",
        help="output folder; each flight goes to DIR/<mission name>",
    )
    parser.add_argument(
        "--link", choices=LINKS, default="udp",
        help="HIL link (default udp, the link `make demo` flies: README.md)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def _f(value: Any, fmt: str = "{:.2f}") -> str:
    return "-" if value is None else fmt.format(value)


def _segments(metrics: dict[str, Any]) -> dict[bool, dict[str, Any]]:
    return {s["adaptive"]: s for s in metrics["tracking"]["segments"]}


def _pulse_errors(metrics: dict[str, Any], adaptive: bool) -> tuple[float | None, ...]:
    sel = [p for p in metrics["pulses"] if p["adaptive"] == adaptive]
    if not sel:
        return None, None
    return (max(p["rms_vs_cmd_deg"] for p in sel), max(p["max_vs_cmd_deg"] for p in sel))


def _sources(metrics: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    out = [("truth", metrics)]
    if "imu_estimate" in metrics:
        out.append(("IMU", metrics["imu_estimate"]))
    return out


def _from_second_adaptive_pulse(m: dict[str, Any]) -> dict[str, Any]:
    """The metrics with the first pulse after the switch-on left out: the adaptation learns
    Λ̂ from that pulse (hover alone does not excite it), the nominal figures hold from the
    second on (the criterion of docs/results.md)."""
    adaptive = sorted(p["t_s"] for p in m["pulses"] if p["adaptive"])
    if len(adaptive) < 2:
        return m
    t2 = adaptive[1] - 1e-9
    keep = dict(m)
    keep["steps"] = [s for s in m["steps"] if not s["adaptive"] or s["t_s"] >= t2]
    keep["pulses"] = [p for p in m["pulses"] if not p["adaptive"] or p["t_s"] >= t2]
    return keep


def table_flight_test_1(metrics: dict[str, Any]) -> str:
    rows = [("", "baseline", "adaptive*")]
    both = (False, True)
    for label, m in _sources(metrics):
        m = _from_second_adaptive_pulse(m)
        steps = {a: summarize_steps(m["steps"], adaptive=a) for a in both}
        pulses = {a: _pulse_errors(m, a) for a in both}
        seg = _segments(m)
        if label == "truth":
            rows.append(("roll steps", *(str(steps[a]["steps"]) for a in both)))
        rows.append(
            (
                f"worst overshoot [%] ({label})",
                *(_f(steps[a]["overshoot_max_pct"], "{:.1f}") for a in both),
            )
        )
        rows.append(
            (
                f"worst 90 % rise time [s] ({label})",
                *(_f(steps[a]["rise_time_max_s"], "{:.3f}") for a in both),
            )
        )
        rows.append(
            (
                f"pulse error vs q_c, worst RMS / max [deg] ({label})",
                *(f"{_f(pulses[a][0])} / {_f(pulses[a][1])}" for a in both),
            )
        )
        rows.append(
            (
                f"error vs q_c over the segment, RMS [deg] ({label})",
                *(_f(seg.get(a, {}).get("rms_vs_cmd_deg")) for a in both),
            )
        )
    return _render(rows) + (
        "\n* adaptive: from the second pulse after the switch-on (the "
        "first one teaches it the control effectiveness)"
    )


def table_flight_test_2(metrics: dict[str, Any]) -> str:
    rows = [("", "baseline", "adaptive")]
    for label, m in _sources(metrics):
        payload = next((e for e in m["payload_events"] if e["action"] == "attach_payload"), None)
        switch = next((e for e in m["adaptation_events"] if e["enabled"]), None)
        rows.append(
            (
                f"roll / pitch offset with payload [deg] ({label})",
                f"{_f(payload and payload['offset_roll_deg'])} / "
                f"{_f(payload and payload['offset_pitch_deg'])}",
                "-",
            )
        )
        rows.append(
            (
                f"tilt [deg] ({label}; adaptive: steady mean)",
                _f(payload and payload["tilt_deg"]),
                _f(switch and switch["steady_tilt_mean_deg"], "{:.3f}"),
            )
        )
        rows.append(
            (
                f"time until the tilt stays < 1 deg [s] ({label})",
                "-",
                _f(switch and switch["time_to_tilt_below_1deg_s"], "{:.3f}"),
            )
        )
    for label, m in _sources(metrics):
        steps = summarize_steps(m["steps"], adaptive=True)
        pulses = _pulse_errors(m, True)
        rows.append(
            (
                f"pulses: worst overshoot [%] / rise [s] ({label})",
                "-",
                f"{_f(steps['overshoot_max_pct'], '{:.1f}')} / "
                f"{_f(steps['rise_time_max_s'], '{:.3f}')}",
            )
        )
        rows.append(
            (
                f"pulses: worst RMS / max vs q_c [deg] ({label})",
                "-",
                f"{_f(pulses[0])} / {_f(pulses[1])}",
            )
        )
    if "estimation_error" in metrics:
        rows.append(
            ("attitude estimation error, RMS [deg]", _f(metrics["estimation_error"]["rms_deg"]), "")
        )
    return _render(rows)


def _render(rows: list[tuple[str, ...]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for k, row in enumerate(rows):
        cells = [row[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(row[1:], widths[1:])]
        lines.append("  ".join(cells))
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


FLIGHTS = (("flight-test-1", table_flight_test_1), ("flight-test-2", table_flight_test_2))


def main(args: argparse.Namespace) -> int:
    from missions.runner import RunError, RunOptions, run_mission

    t0 = time.perf_counter()
    results = []
    for name, table in FLIGHTS:
        try:
            mission = load_mission(name)
            options = RunOptions(
                out_dir=Path(args.out) / name,
                link=args.link,
                progress=None if args.quiet else sys.stderr,
            )
            result = run_mission(mission, options)
        except (MissionError, RunError) as exc:
            print(f"quadhil demo: {name}: {exc}", file=sys.stderr)
            return 1
        results.append((mission, result, table))
    for mission, result, table in results:
        rtf = result.metrics.get("real_time_factor")
        print(f"\n{mission.name}: {mission.description}")
        link = result.metrics.get("link", args.link)
        print(
            f"  {result.metrics['flight_s']:.1f} s of flight over {link}, lockstep, "
            f"{_f(rtf, '{:.1f}')}x real time"
        )
        print(table(result.metrics))
        print("plots:")
        for path in result.plots:
            print(f"  {path}")
    print(
        f"\ndemo: {len(results)} flights in {time.perf_counter() - t0:.1f} s; outputs in "
        f"{args.out}/"
    )
    return 0

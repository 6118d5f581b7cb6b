"""A flown mission's outputs (DESIGN §7): the tick logs joined into ``telemetry.parquet`` and
``telemetry.csv``, the verdict, ``metrics.json`` and the plots, as ``RunResult``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from missions.mission_file import Mission
from missions.run_options import RunError, RunOptions, RunResult, say
from missions.run_processes import read_json


def _with_vehicle_counters(out: Path, extra: dict[str, Any]) -> dict[str, Any]:
    """``extra`` with our vehicle's side of the links (HIL counters, ground link), when it
    wrote its summary."""
    vehicle = read_json(out / "vehicle_summary.json")
    if vehicle is None:
        return extra
    return dict(extra, link_counters={**extra.get("link_counters", {}),
                                      "vehicle": vehicle["counters"]},
                ground_link_counters=vehicle.get("ground"))


def _write_metrics(out: Path, metrics: dict[str, Any]) -> None:
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")


def outputs(
    mission: Mission,
    out: Path,
    extra: dict[str, Any],
    wall_s: float,
    options: RunOptions,
    aborted: str | None = None,
    plotter: Any = None,
) -> RunResult:
    from hil_bridge.ticklog import read_ticklog, write_csv, write_log
    from missions.metrics import Telemetry, compute_metrics
    from missions.telemetry import TELEMETRY_COLUMNS, TelemetryError, join_logs
    from missions.verdict import LinkHealth, judge_flight

    try:
        data = join_logs(out / "plant.csv", out / "vehicle.csv")
    except TelemetryError as exc:
        why = f"{aborted}; " if aborted else ""
        if aborted:  # no telemetry to judge (e.g. a vehicle killed before its first flush)
            from missions.verdict import ABORTED, FlightVerdict

            verdict = FlightVerdict(ABORTED, f"{aborted} (no telemetry: {exc})")
            _write_metrics(out, {"status": ABORTED, "verdict": verdict.as_dict(),
                                 **_with_vehicle_counters(out, extra), "run_wall_s": wall_s})
        raise RunError(f"{mission.name}: {why}{exc}") from None
    telemetry_csv = out / "telemetry.csv"
    write_log(out / "telemetry.parquet", TELEMETRY_COLUMNS, data)
    if plotter is not None:
        plotter.draw(out)  # drawn in their processes while the metrics are computed
    write_csv(telemetry_csv, TELEMETRY_COLUMNS, data)
    if options.logs == "all":  # the processes' own logs as text too
        for name in ("plant.csv", "vehicle.csv"):
            if not (out / name).is_file():
                write_csv(out / name, *read_ticklog(out / name))
    tel = Telemetry.from_rows(TELEMETRY_COLUMNS, data)  # the file's values, bit for bit
    if aborted is None and tel.n and tel.t_s[-1] + 1.5 / mission.rate_hz < mission.duration_s:
        aborted = f"the flight ended at t = {tel.t_s[-1]:.3f} s of {mission.duration_s:g} s"
    verdict = judge_flight(
        tel, link=LinkHealth.from_plant_summary(extra.get("plant_end")), aborted=aborted
    )
    extra = _with_vehicle_counters(out, dict(extra, run_wall_s=wall_s, rows=tel.n))
    metrics = compute_metrics(tel, mission, extra=extra)
    metrics = {"status": verdict.status, "verdict": verdict.as_dict(), **metrics}
    _write_metrics(out, metrics)
    plots = _collect_plots(plotter, mission)
    say(
        options,
        f"run: {mission.name}: {tel.n} ticks, {metrics['flight_s']:.2f} s of flight, "
        f"{extra.get('real_time_factor') or float('nan'):.1f}x real time; outputs "
        f"in {out}",
    )
    return RunResult(out, telemetry_csv, metrics, plots, wall_s, tel, verdict)


def _collect_plots(plotter: Any, mission: Mission) -> list[Path]:
    if plotter is None:
        return []
    from missions.plot_process import PlotError

    try:
        return plotter.collect()
    except PlotError as exc:
        raise RunError(f"{mission.name}: {exc}") from None

"""How a plant run is asked for and how it ended: the pacing modes, ``PlantRunResult``, its
end-of-run lines (``print_summary``) and its ``summary.json`` (``write_summary_json``).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any, TextIO

MODES = ("lockstep", "realtime")


class PlantRunError(RuntimeError):
    """The run could not be completed (peer lost before the end, no peer at all)."""


@dataclass(frozen=True)
class PlantRunResult:
    """How a run ended.

    ended : "duration" (mission time reached), "peer_lost" (the peer went away after the
        flight started, or while no duration was set), "ticks" (``max_ticks`` reached).
    ticks : ticks simulated with an actuator frame (logged rows); boot_ticks : held boot
        ticks; flight_ticks : ticks after flight start.
    sim_time_s : simulation time of the last tick; wall_time_s : wall time of the run from
        the peer's arrival (boot included).
    invalid_commands : non-finite motor commands seen (the motor kept its last command).
    link_losses : real-time mode, times the link went silent for ``link_loss_s``.
    counters : the link counters at the end (``LinkCountersSnapshot``).
    realtime : real-time mode, the pacing statistics (``RealtimeStats``), else None.
    first_link_loss_s : mission time [s] of the first link loss (None: none, or before
        flight start).
    ground_hit : (mission time [s], height [m]) when the vehicle came down to the ground
        after having flown (None: it did not).
    mission_time_s : mission time of the last tick (None: not armed yet).
    armed_reply_t_us : the ``time_usec`` the first armed reply answered (the vehicle's flight
        start; None: not armed yet).
    vehicle_counters : ``run_memory``: the vehicle end's link counters at the end (else None).
    """

    ended: str
    ticks: int
    boot_ticks: int
    flight_ticks: int
    sim_time_s: float
    wall_time_s: float
    invalid_commands: int
    link_losses: int
    counters: Any
    realtime: Any = None
    first_link_loss_s: float | None = None
    ground_hit: tuple[float, float] | None = None
    mission_time_s: float | None = None
    armed_reply_t_us: int | None = None
    vehicle_counters: Any = None

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float("nan")


def print_summary(result: PlantRunResult, url: str, stream: TextIO = sys.stderr) -> None:
    """The end-of-run lines: how it ended, ticks, times, real-time factor, link counters."""
    print(
        f"plant: ended ({result.ended}) after {result.ticks} ticks "
        f"({result.flight_ticks} in flight, {result.boot_ticks} boot), sim t "
        f"{result.sim_time_s:.3f} s in {result.wall_time_s:.2f} s wall "
        f"({result.real_time_factor:.2f}x real time)"
        + (f", {result.invalid_commands} invalid motor commands" if result.invalid_commands
           else "")
        + (f", link lost {result.link_losses} times" if result.link_losses else ""),
        file=stream,
    )
    rt = result.realtime
    if rt is not None:
        print(f"plant: real-time pacing: {rt.ticks} ticks, {rt.late_ticks} late (max "
              f"{rt.max_lateness_us:.0f} µs), {rt.resyncs} resyncs, wake error p99 "
              f"{rt.wake_error_p99_us:.0f} µs", file=stream)
    print(result.counters.format(url), file=stream, flush=True)


def write_summary_json(result: PlantRunResult, path: str | os.PathLike, verdict: Any) -> None:
    """The run's end as JSON: how it ended, ticks, times, real-time factor, link counters,
    (real time) the pacing statistics, the verdict (the caller's, a record with ``as_dict()``:
    ``missions.verdict.plant_verdict``; key ``verdict``) and
    the process's peak resident memory so far (``peak_rss_mb``, ``hil_bridge.peak_rss``);
    NaN becomes null."""
    import dataclasses
    import json
    import math

    from hil_bridge.peak_rss import peak_rss_mb

    def clean(value: Any) -> Any:
        if isinstance(value, float):
            return value if math.isfinite(value) else None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        return value

    doc = {
        "ended": result.ended, "ticks": result.ticks, "boot_ticks": result.boot_ticks,
        "flight_ticks": result.flight_ticks, "sim_time_s": result.sim_time_s,
        "wall_time_s": result.wall_time_s, "real_time_factor": result.real_time_factor,
        "invalid_commands": result.invalid_commands, "link_losses": result.link_losses,
        "counters": result.counters.as_dict(),
        "realtime": dataclasses.asdict(result.realtime) if result.realtime is not None
        else None,
        "first_link_loss_s": result.first_link_loss_s,
        "ground_hit": list(result.ground_hit) if result.ground_hit else None,
        "armed_reply_t_us": result.armed_reply_t_us,
        "verdict": verdict.as_dict(),
        "peak_rss_mb": peak_rss_mb(),
    }
    with open(path, "w", encoding="utf-8") as f:
        json.dump(clean(doc), f, indent=2)
        f.write("\n")

"""Flying a campaign: one flight (``fly_flight``, the task), the engines that spread flights
over processes (``missions.campaign_pools``), and the driver (``run_campaign``) that streams
rows to disk and resumes.

* ``fly_flight`` flies one flight with the runner's in-memory flight (``run_mission`` over the
  ``memory`` link, in a scratch folder removed afterwards) and returns its row: parameters,
  law, the figures of ``campaign_file.METRICS``, status, message, wall time. Whatever goes
  wrong becomes the row's status and message; it never raises.
* ``LocalEngine``: one process per core (``concurrent.futures``, spawn), workers deaf to
  SIGINT so that Ctrl-C reaches the driver alone; the driver then lets the flights in the air
  land, writes them, and stops (a second Ctrl-C kills the workers).
* ``DaskEngine``: the flights are tasks of a ``dask.distributed`` scheduler (``Client(address)``
  or a given client); a killed worker's tasks are rerun by the scheduler elsewhere, and the
  driver keeps a flight's row once however often it ran.
Both submit a window of flights ahead of the workers (not the whole campaign), so an
interrupted campaign has little to cancel, and yield rows as flights finish.
"""

from __future__ import annotations

import math
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from missions.campaign_file import Campaign, Flight
from missions.campaign_store import Row, open_store, parameter_columns

if TYPE_CHECKING:
    from missions.campaign_pools import DaskEngine, LocalEngine

_FLIGHT_LOCK = threading.Lock()  # one flight at a time per process: it is GIL-bound anyway


class CampaignRunError(RuntimeError):
    """The campaign stopped before its end (its finished flights are on disk)."""


# -- one flight ---------------------------------------------------------------------------
class FlightTimeout(BaseException):
    """A flight took more wall time than its limit (a BaseException, as KeyboardInterrupt:
    the runner's ``except Exception`` handlers do not turn it into another error)."""


def timeout_for(flight: Flight) -> float:
    """Wall-time limit of one flight [s]: the runner's bound for a process flight."""
    return 60.0 + 20.0 * float(flight.tables["mission"]["duration_s"])


def fly_flight(flight: Flight, timeout_s: float | None = None) -> Row:
    """Fly one flight in memory and return its row (never raises for a failed flight).

    timeout_s : wall-time limit (default ``timeout_for``), enforced by SIGALRM where the
    flight runs in a process's main thread (local engine); a Dask task runs in a worker
    thread, where no signal can interrupt it.
    """
    from missions.mission_file import mission_from_tables
    from missions.runner import RunOptions, run_mission

    row: Row = {"flight": flight.index, "sample": flight.sample, "law": flight.law}
    row.update(flight.values)
    limit = timeout_for(flight) if timeout_s is None else timeout_s
    alarm = threading.current_thread() is threading.main_thread()
    with _FLIGHT_LOCK:
        t0 = time.perf_counter()
        scratch = Path(tempfile.mkdtemp(prefix=f"quadhil-flight-{flight.index}-"))
        alarm_state = _AlarmState()
        old = signal.signal(signal.SIGALRM, alarm_state.handler) if alarm else None
        try:
            if alarm:  # again every RETIME_S: Python drops a signal's exception raised in a
                # __del__ (a file closed by the collector), so one alarm could be lost
                signal.setitimer(signal.ITIMER_REAL, limit, RETIME_S)
            mission = mission_from_tables(flight.tables, source=flight.source)
            options = RunOptions(out_dir=scratch, progress=None, plots=False, gcs_url=None)
            result = run_mission(mission, options)
            if alarm_state.fired:  # past its limit, every alarm swallowed: still too long
                raise FlightTimeout
            row.update(flight_figures(result, mission))
            row["status"], row["message"] = flight_status(result.metrics)
        except FlightTimeout:
            alarm_state.caught = True
            row["status"], row["message"] = "timed out", f"no end after {limit:g} s of wall time"
        except Exception as exc:  # the row says what went wrong; the campaign goes on
            row["status"], row["message"] = "failed", f"{type(exc).__name__}: {exc}"
        finally:
            if alarm:
                signal.setitimer(signal.ITIMER_REAL, 0.0)
                signal.signal(signal.SIGALRM, old)
            shutil.rmtree(scratch, ignore_errors=True)
        row["wall_s"] = time.perf_counter() - t0
    return row


RETIME_S = 0.5  # the wall-time alarm repeats at this interval until the flight ends


class _AlarmState:
    """The flight's SIGALRM: each alarm raises ``FlightTimeout`` until one is caught."""

    def __init__(self) -> None:
        self.fired = False
        self.caught = False

    def handler(self, signum, frame) -> None:
        self.fired = True
        if not self.caught:
            raise FlightTimeout


def flight_figures(result: Any, mission: Any) -> dict[str, Any]:
    """The campaign's figures of one flight: evaluate's scorecard entry, with the hover tilt
    over the 1 s before the first roll pulse."""
    from controller.law.events import RollPulses
    from missions.evaluate import score
    from missions.metrics import _window, tilt_error_deg

    tel = result.telemetry
    t_pulses = min(e.t_us for e in mission.controller_events if isinstance(e, RollPulses)) * 1e-6
    tilt = tilt_error_deg(tel)[_window(tel.t_s, max(0.0, t_pulses - 1.0), t_pulses)]
    figures = score(result.metrics, float(tilt.mean()) if len(tilt) else math.nan)
    return {k: (v if v is None or math.isfinite(v) else None) for k, v in figures.items()}


def flight_status(metrics: dict[str, Any]) -> tuple[str, str]:
    """(status, message) of a flown flight: the runner's verdict (``metrics["status"]``: ok,
    lost control, link lost, aborted; ``metrics["verdict"]``: its reason and time), or "ok"
    from a runner that judges no verdict (the flight ran to its end, its figures computed)."""
    status = metrics.get("status")
    if status is None:
        return "ok", ""
    verdict = metrics.get("verdict") or {}
    reason, t_s = str(verdict.get("reason") or ""), verdict.get("t_s")
    when = f"at t = {t_s:.3f} s: " if reason and t_s is not None else ""
    return str(status), when + reason


def failed_row(flight: Flight, message: str) -> Row:
    return {
        "flight": flight.index,
        "sample": flight.sample,
        "law": flight.law,
        **flight.values,
        "status": "failed",
        "message": message,
        "wall_s": None,
    }


# -- the driver ---------------------------------------------------------------------------
@dataclass
class Progress:
    """done / failures / flights per minute / time left, on one line."""

    total: int
    resumed: int
    stream: TextIO | None
    started: float = 0.0
    flown: int = 0
    failed: int = 0
    _last: float = 0.0

    def update(self, row: Row, force: bool = False) -> None:
        self.flown += 1
        self.failed += row.get("status") != "ok"
        now = time.perf_counter()
        if self.stream is None or (now - self._last < 1.0 and not force):
            return
        self._last = now
        self.stream.write(self.line(now) + ("\r" if self.stream.isatty() else "\n"))
        self.stream.flush()

    def rate_per_min(self, now: float | None = None) -> float:
        elapsed = (now or time.perf_counter()) - self.started
        return 60.0 * self.flown / elapsed if elapsed > 0 else math.nan

    def line(self, now: float) -> str:
        done = self.resumed + self.flown
        rate = self.rate_per_min(now)
        left = (self.total - done) / rate * 60.0 if rate > 0 else math.nan
        return (
            f"campaign: {done}/{self.total} flights, {self.failed} failed, "
            f"{rate:.1f} flights/min, {_duration(left)} left"
        )


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    m, sec = divmod(int(round(s)), 60)
    return f"{m} min {sec:02d} s" if m else f"{sec} s"


@dataclass(frozen=True)
class CampaignRun:
    """What one call of ``run_campaign`` did."""

    flights: int
    resumed: int
    flown: int
    failed: int
    wall_s: float
    flights_per_min: float
    complete: bool
    engine: str = ""


def run_campaign(
    campaign: Campaign,
    out: Path,
    engine: LocalEngine | DaskEngine,
    progress: TextIO | None = sys.stderr,
    on_row: Callable[[Row], None] | None = None,
) -> CampaignRun:
    """Fly every flight of ``campaign`` not yet in ``out``/flights.csv, streaming rows to it.
    Ctrl-C, a killed worker or a lost scheduler lose no finished flight: the same call
    resumes. Raises KeyboardInterrupt / CampaignRunError after saving what landed."""
    store = open_store(Path(out), campaign)
    missing = [k for k in range(campaign.n_flights) if k not in store.rows]
    resumed = campaign.n_flights - len(missing)
    prog = Progress(campaign.n_flights, resumed, progress, started=time.perf_counter())
    if progress is not None:
        what = f"resuming: {resumed} on disk, " if resumed else ""
        print(
            f"campaign {campaign.name}: {campaign.n_flights} flights ({campaign.samples} samples "
            f"x {len(campaign.laws)} laws), {what}{len(missing)} to fly on {engine.name}",
            file=progress,
            flush=True,
        )
    try:
        for row in engine.fly(campaign.flight(k) for k in missing):
            if store.append(row):
                prog.update(row)
                if on_row is not None:
                    on_row(row)
    finally:
        store.close()
    wall = time.perf_counter() - prog.started
    complete = len(store.rows) == campaign.n_flights
    if complete:
        store.finalize()
    if progress is not None and prog.flown:
        print(prog.line(time.perf_counter()), file=progress, flush=True)
    return CampaignRun(
        campaign.n_flights,
        resumed,
        prog.flown,
        prog.failed,
        wall,
        prog.rate_per_min(),
        complete,
        engine.name,
    )


__all__ = [
    "CampaignRun",
    "CampaignRunError",
    "fly_flight",
    "parameter_columns",
    "run_campaign",
]

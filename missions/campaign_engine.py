"""Flying a campaign: one flight (``fly_flight``, the task), the engines that spread flights
over processes, and the driver (``run_campaign``) that streams rows to disk and resumes.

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

import contextlib
import itertools
import math
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TextIO

from missions.campaign_file import Campaign, Flight
from missions.campaign_store import Row, open_store, parameter_columns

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
        old = signal.signal(signal.SIGALRM, _raise_timeout) if alarm else None
        try:
            if alarm:
                signal.setitimer(signal.ITIMER_REAL, limit)
            mission = mission_from_tables(flight.tables, source=flight.source)
            options = RunOptions(out_dir=scratch, progress=None, plots=False, gcs_url=None)
            result = run_mission(mission, options)
            row.update(flight_figures(result, mission))
            row["status"], row["message"] = flight_status(result.metrics)
        except FlightTimeout:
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


def _raise_timeout(signum, frame) -> None:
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


def _failed_row(flight: Flight, message: str) -> Row:
    return {
        "flight": flight.index,
        "sample": flight.sample,
        "law": flight.law,
        **flight.values,
        "status": "failed",
        "message": message,
        "wall_s": None,
    }


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's to handle


# -- engines ------------------------------------------------------------------------------
class LocalEngine:
    """``jobs`` worker processes on this machine (default: one per core)."""

    def __init__(self, jobs: int | None = None):
        import os

        self.jobs = max(1, jobs or os.cpu_count() or 1)
        self.name = f"local, {self.jobs} processes"

    def fly(self, flights: Iterable[Flight]) -> Iterator[Row]:
        source: Iterator[Flight] = iter(flights)
        deaths: dict[int, int] = {}
        while True:  # one pass per pool; a pool whose worker died is replaced
            pool = ProcessPoolExecutor(
                self.jobs, mp_context=get_context("spawn"), initializer=_worker_init
            )
            running: dict[Future, Flight] = {}
            again: list[Flight] = []
            try:
                self._fill(pool, running, source)
                while running and not again:
                    done, _ = wait(running, return_when=FIRST_COMPLETED)
                    for fut in done:
                        flight = running.pop(fut)
                        try:
                            row = fut.result()
                        except BrokenProcessPool:
                            deaths[flight.index] = deaths.get(flight.index, 0) + 1
                            if deaths[flight.index] >= 2:
                                yield _failed_row(flight, "its worker process died twice")
                            else:
                                again.append(flight)
                            continue
                        yield row
                    if not again:
                        self._fill(pool, running, source)
            except KeyboardInterrupt:
                yield from self._land(pool, running)
                raise
            finally:
                pool.shutdown(wait=not again, cancel_futures=True)
            if not again:
                return
            source = itertools.chain(again, running.values(), source)

    def _fill(self, pool, running: dict, source: Iterator[Flight]) -> None:
        while len(running) < 2 * self.jobs:
            flight = next(source, None)
            if flight is None:
                return
            running[pool.submit(fly_flight, flight)] = flight

    def _land(self, pool: ProcessPoolExecutor, running: dict) -> Iterator[Row]:
        """After Ctrl-C: cancel what has not started, write what is in the air; a second
        Ctrl-C kills the workers."""
        for fut in running:
            fut.cancel()
        try:
            for fut in [f for f in running if not f.cancelled()]:
                with contextlib.suppress(BrokenProcessPool):
                    yield fut.result()
        except KeyboardInterrupt:
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.kill()


class DaskEngine:
    """Flights as tasks of a ``dask.distributed`` scheduler at ``address``
    (``tcp://HOST:PORT``), or of a ``client`` the caller owns."""

    def __init__(self, address: str | None = None, client: Any = None):
        self.address, self.client = address, client
        where = address if client is None else client.scheduler.address
        self.name = f"the Dask scheduler {where}"

    def fly(self, flights: Iterable[Flight]) -> Iterator[Row]:
        import uuid

        from distributed import Client, as_completed

        own = self.client is None
        try:
            client = self.client or Client(self.address, timeout="30s")
        except (OSError, TimeoutError) as exc:
            raise CampaignRunError(
                f"cannot reach the Dask scheduler {self.address}: {exc}"
            ) from None
        token = uuid.uuid4().hex[:8]  # task keys of this session: never another's cached result
        todo = iter(flights)
        running: dict[str, tuple[Any, Flight]] = {}
        try:
            window = max(8, 4 * sum(client.nthreads().values()))
            ac = as_completed()
            self._fill(client, ac, running, todo, window, token)
            for fut in ac:
                _, flight = running.pop(fut.key)
                if fut.status == "finished":
                    yield fut.result()
                else:  # e.g. KilledWorker: the task took down workers more than allowed
                    exc = fut.exception()
                    yield _failed_row(flight, f"{type(exc).__name__}: {exc}")
                fut.release()
                self._fill(client, ac, running, todo, window, token)
        except (OSError, TimeoutError) as exc:
            raise CampaignRunError(f"lost the Dask scheduler: {exc}") from None
        finally:
            with contextlib.suppress(Exception):
                client.cancel([fut for fut, _ in running.values()])
            if own:
                client.close()

    @staticmethod
    def _fill(client, ac, running: dict, todo: Iterator[Flight], window: int, token: str) -> None:
        while len(running) < window:
            flight = next(todo, None)
            if flight is None:
                return
            key = f"quadhil-flight-{token}-{flight.index}"
            fut = client.submit(fly_flight, flight, key=key, pure=False)
            running[fut.key] = (fut, flight)
            ac.add(fut)


@contextlib.contextmanager
def local_dask_cluster(n_workers: int) -> Iterator[Any]:
    """A client of a ``distributed.LocalCluster`` of ``n_workers`` worker processes, one
    thread each, on 127.0.0.1 (no dashboard): a Dask cluster on this machine."""
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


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
    "DaskEngine",
    "LocalEngine",
    "fly_flight",
    "parameter_columns",
    "run_campaign",
]

"""The engines that spread a campaign's flights (``missions.campaign_engine.fly_flight``) over
processes: ``LocalEngine`` (this machine's cores) and ``DaskEngine`` (a ``dask.distributed``
scheduler), with ``local_dask_cluster`` for one on this machine. See
``missions.campaign_engine`` for how the driver uses them.
"""

from __future__ import annotations

import contextlib
import itertools
import signal
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from typing import Any

from missions.campaign_engine import CampaignRunError, failed_row, fly_flight
from missions.campaign_file import Flight
from missions.campaign_store import Row


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's to handle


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
                                yield failed_row(flight, "its worker process died twice")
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
                    yield failed_row(flight, f"{type(exc).__name__}: {exc}")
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

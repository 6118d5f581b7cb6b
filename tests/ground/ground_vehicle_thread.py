"""A vehicle for the MAVSDK tests: a GroundLink and a flight core served by one thread at 1 kHz
on the wall clock, as the vehicle process's loop does."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from controller.vehicle.ground_link import GroundLink


class VehicleThread:
    """Every ``period_s``: ``tick(dt_s)`` (the core's step, e.g. the fake's dynamics or a plant
    tick plus ``FlightCore.step``), then ``GroundLink.service(now)``, until ``stop``.

    The core is touched only by this thread while it runs; tests read it under ``lock``.
    """

    def __init__(
        self,
        urls: list[str],
        vehicle,
        tick: Callable[[float], None],
        *,
        period_s: float = 1e-3,
        **gl_kwargs,
    ) -> None:
        self.vehicle = vehicle
        self.gl = GroundLink(urls, vehicle, **gl_kwargs)
        self.lock = threading.Lock()
        self._tick = tick
        self._period_s = period_s
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self.iterations = 0
        self._thread = threading.Thread(target=self._run, name="ground-vehicle", daemon=True)

    def start(self) -> VehicleThread:
        self._thread.start()
        return self

    def _run(self) -> None:
        last = time.monotonic()
        next_t = last
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                with self.lock:
                    self._tick(now - last)
                    self.gl.service(now)
                self.iterations += 1
                last = now
                next_t += self._period_s
                delay = next_t - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -0.05:  # far behind (a loaded machine): do not try to catch up
                    next_t = time.monotonic()
        except BaseException as exc:  # reported by stop()
            self.error = exc

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.gl.close()
        if self._thread.is_alive():
            raise RuntimeError("vehicle thread did not stop within 5 s")
        if self.error is not None:
            raise RuntimeError(f"vehicle thread failed: {self.error!r}") from self.error

"""A vehicle for the MAVSDK tests: GroundLink + FakeVehicle in a thread at 1 kHz wall clock."""

from __future__ import annotations

import threading
import time

from ground_fakes import FakeVehicle

from controller.ground_link import GroundLink


class VehicleThread:
    """Runs ``vehicle.step`` and ``GroundLink.service`` every millisecond until ``stop``.

    The fake core is touched only by this thread while it runs; tests read it under
    ``lock`` (``with vt.lock: ...``).
    """

    def __init__(self, urls: list[str], *, vehicle: FakeVehicle | None = None, **gl_kwargs) -> None:
        self.vehicle = vehicle or FakeVehicle()
        self.gl = GroundLink(urls, self.vehicle, **gl_kwargs)
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="ground-vehicle", daemon=True)
        self.max_service_s = 0.0

    def start(self) -> VehicleThread:
        self._thread.start()
        return self

    def _run(self) -> None:
        period = 1e-3
        last = time.monotonic()
        next_t = last
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                with self.lock:
                    self.vehicle.step(now - last)
                    self.gl.service(now)
                last = now
                next_t += period
                delay = next_t - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                else:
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

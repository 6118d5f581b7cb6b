"""``quadhil bench`` part ``firmware``: one tick of the C law (host build, in-process) beside
one tick of the Python law, measured in the same run on the same sensor stream.

The stream is the controller part's synthetic one (``controller.bench._stream``: a rolling,
pitching vehicle, IMU every tick, magnetometer 100 Hz, baro 50 Hz, GPS 10 Hz), flown armed
from its first tick. The C core runs it through ``fc_replay`` in batches of BATCH ticks, one
ctypes call a batch, so the figure is the law's own time, not the call's: per tick, the median
over batches of batch time / BATCH. Beside it the same C tick called once per tick through
ctypes (what an in-process Python caller pays) and the Python ``FlightCore.step`` (median of
per-step times, as ``controller_step_us``).

Figures (µs): firmware_c_step_us (adaptation on), firmware_c_step_baseline_us (off),
firmware_c_step_ctypes_us, firmware_py_step_us, and firmware_py_over_c (the ratio of the two
step times, adaptation on). Needs a C compiler: the library is built if it is missing.
"""

from __future__ import annotations

import statistics
import time

from controller.bench import _stream, _time_steps, tick_times_ns
from controller.core.c_law import CFlightCore, Stream, load
from controller.core.setup import VehicleSetup
from missions.firmware_build import build_law

BATCH = 100


def _c_core(lib, adaptive: bool) -> CFlightCore:
    core = CFlightCore(lib, VehicleSetup(param_overrides={"ADAPTIVE": int(adaptive)}))
    core.arm()
    return core


def _time_c_batches(lib, stream: Stream, adaptive: bool, warm: int) -> float:
    core = _c_core(lib, adaptive)
    core.replay_stream(stream, 0, warm)
    clock = time.perf_counter_ns
    per_tick = []
    for start in range(warm, stream.n - BATCH + 1, BATCH):
        t0 = clock()
        core.replay_stream(stream, start, BATCH)
        per_tick.append((clock() - t0) / BATCH)
    return statistics.median(per_tick) / 1e3


def _time_c_calls(lib, frames, gps: dict, warm: int) -> float:
    return statistics.median(tick_times_ns(_c_core(lib, True), frames, gps, warm)) / 1e3


def run(quick: bool = False) -> dict[str, float]:
    n = 2000 if quick else 20000
    warm = 500 if quick else 2000
    lib = load(build_law())
    frames, gps = _stream(n + warm)
    stream = Stream(frames, [gps.get(k) for k in range(len(frames))])
    py = statistics.median(_time_steps(True, n, warm)) / 1e3
    c_on = _time_c_batches(lib, stream, True, warm)
    c_off = _time_c_batches(lib, stream, False, warm)
    c_call = _time_c_calls(lib, frames, gps, warm)
    return {
        "firmware_c_step_us": c_on,
        "firmware_c_step_baseline_us": c_off,
        "firmware_c_step_ctypes_us": c_call,
        "firmware_py_step_us": py,
        "firmware_py_over_c": py / c_on,
    }


if __name__ == "__main__":
    for key, value in run().items():
        print(f"{key:32s} {value:10.2f}")

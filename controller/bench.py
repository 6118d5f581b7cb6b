"""``quadhil bench`` part ``controller``: the cost of one controller step in CPython.

The step is what the vehicle does per tick: estimator (complementary filter with GPS aiding,
magnetometer, baro), sequencer, trajectory generator, baseline law, MRAC (update laws,
projection, predictor), height hold, prioritized allocation, ESC map, PCH motor model and the
log row. It is timed on a synthetic but complete sensor stream (a rolling, pitching vehicle;
IMU every tick, magnetometer at 100 Hz, baro at 50 Hz, GPS at 10 Hz), median of per-step
``perf_counter_ns``. Beside it, the reference the contributing rules quote: the baseline law
alone in plain floats and the same law written with numpy 3-vectors.

Figures (µs): controller_step_us (adaptation on), controller_step_p90_us,
controller_step_baseline_us (adaptation off), controller_law_us, controller_law_numpy_us,
controller_law_px4_us, controller_law_lee_us;
then the ground link's (``controller.vehicle.ground_link_bench``: its ``service()`` per loop pass).
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from controller.core.flight_core import FlightCore
from controller.core.setup import VehicleSetup
from controller.law.baseline import PaperBaseline
from hil_bridge.records import (
    FIELDS_BARO,
    FIELDS_IMU,
    FIELDS_MAG,
    GpsFrame,
    SensorFrame,
)


def _stream(n: int) -> tuple[list[SensorFrame], dict[int, GpsFrame]]:
    frames = []
    gps = {}
    g = 9.80665
    for k in range(n):
        t = (k + 1) * 1000
        s, c = math.sin(0.006 * k), math.cos(0.006 * k)
        roll, pitch = 0.3 * s, 0.2 * c
        fields = FIELDS_IMU | (FIELDS_MAG if k % 10 == 0 else 0) | (FIELDS_BARO if k % 20 == 0
                                                                     else 0)
        accel = (g * math.sin(pitch) * 0.05, -g * math.sin(roll) * 0.05, -g)
        gyro = (1.8 * c, -1.2 * s, 0.05 * s)
        frames.append(SensorFrame(t, accel, gyro, (0.21, 0.01, 0.43), 955.2 + 0.01 * s, 0.0,
                                  489.5, 11.8, fields))
        if k % 100 == 0:
            gps[k] = GpsFrame(t, 47.397742, 8.545594, 489.5, (0.1 * s, 0.1 * c, 0.0), 0.1,
                              None, 0.5, 0.8)
    return frames, gps


def _time_steps(adaptive: bool, n: int, warm: int) -> list[int]:
    core = FlightCore(VehicleSetup(param_overrides={"ADAPTIVE": int(adaptive)}))
    core.arm()
    frames, gps = _stream(n + warm)
    return tick_times_ns(core, frames, gps, warm, core.log_row)


def tick_times_ns(core, frames, gps: dict, warm: int, after=None) -> list[int]:
    """Wall time [ns] of each tick after the first ``warm``: the GPS fix of the tick (``gps``:
    tick index -> GpsFrame), ``core.step`` and ``after()`` (e.g. the log row), timed together
    (a Python ``FlightCore`` or the C one, ``controller.core.c_law.CFlightCore``)."""
    out = []
    clock = time.perf_counter_ns
    for k, f in enumerate(frames):
        fix = gps.get(k)
        t0 = clock()
        if fix is not None:
            core.set_gps(fix)
        core.step(f, None)
        if after is not None:
            after()
        t1 = clock()
        if k >= warm:
            out.append(t1 - t0)
    return out


def law_numpy(j: np.ndarray, kq: float, kw: float, q, w, qc, wc, wcd):
    """The baseline law (24, derived) on numpy 3-vectors: the timing reference of the float
    code and, in tests/controller/test_ctl_baseline.py, its oracle (same torque to ~1e-15)."""
    qw, qv = q[0], q[1:]
    cw, cv = qc[0], -qc[1:]
    ew = cw * qw - cv @ qv
    ev = cw * qv + qw * cv + np.cross(cv, qv)
    t = 2.0 * np.cross(ev, wc)
    bc = wc - ew * t + np.cross(ev, t)
    t = 2.0 * np.cross(ev, wcd)
    ad = wcd - ew * t + np.cross(ev, t)
    if ew < 0.0:
        ew, ev = -ew, -ev
    s = np.linalg.norm(ev)
    lg = ev * (math.atan2(s, ew) / s) if s > 1e-6 else ev / ew
    nu = ad - np.cross(w, bc) - kq * lg - kw * (w - bc)
    return np.cross(w, j * w) + j * nu


def _law_inputs() -> tuple:
    """(q, ω, q_c, ω_c, ω̇_c) of the law timings: one tilted estimate, one command."""
    q = (0.98, 0.1, -0.15, 0.05)
    nq = math.sqrt(sum(x * x for x in q))
    q = tuple(x / nq for x in q)
    qc = (0.99, 0.12, -0.05, 0.0)
    nq = math.sqrt(sum(x * x for x in qc))
    qc = tuple(x / nq for x in qc)
    return q, (0.5, -0.3, 0.1), qc, (0.4, -0.2, 0.0), (3.0, 1.0, -0.5)


def _time_law(n: int) -> tuple[float, float]:
    law = PaperBaseline((6.5e-3, 6.5e-3, 1.2e-2), 300.0, 17.0)
    q, w, qc, wc, wcd = _law_inputs()
    clock = time.perf_counter_ns
    a = []
    for _ in range(n):
        t0 = clock()
        law.torque(q, w, qc, wc, wcd)
        a.append(clock() - t0)
    args = [np.array(v, dtype=float) for v in (q, w, qc, wc, wcd)]
    j = np.array((6.5e-3, 6.5e-3, 1.2e-2))
    b = []
    for _ in range(n):
        t0 = clock()
        law_numpy(j, 300.0, 17.0, *args)
        b.append(clock() - t0)
    return statistics.median(a) / 1e3, statistics.median(b) / 1e3


def _time_peer_laws(n: int) -> dict[str, float]:
    """Median cost of one call of each peer law on ``_law_inputs``."""
    from controller.law.params import DesignParams, rotor_geometry
    from controller.peers.lee import LeeGeometric
    from controller.peers.px4 import Px4Cascade

    q, w, qc, wc, wcd = _law_inputs()
    design = DesignParams()
    laws = {
        "controller_law_px4_us": Px4Cascade(design, rotor_geometry("paper", design.arm_length_m),
                                            1e-3),
        "controller_law_lee_us": LeeGeometric(design),
    }
    clock = time.perf_counter_ns
    out = {}
    for key, law in laws.items():
        times = []
        for _ in range(n):
            t0 = clock()
            law.torque(q, w, qc, wc, wcd)
            times.append(clock() - t0)
        out[key] = statistics.median(times) / 1e3
    return out


def run(quick: bool = False) -> dict[str, float]:
    n = 2000 if quick else 20000
    warm = 500 if quick else 2000
    on = _time_steps(True, n, warm)
    off = _time_steps(False, n, warm)
    law, law_np = _time_law(n // 4)
    on_sorted = sorted(on)
    figures = {
        "controller_step_us": statistics.median(on) / 1e3,
        "controller_step_p90_us": on_sorted[int(0.9 * len(on_sorted))] / 1e3,
        "controller_step_baseline_us": statistics.median(off) / 1e3,
        "controller_law_us": law,
        "controller_law_numpy_us": law_np,
        **_time_peer_laws(n // 4),
    }
    # the ground link's own figures (its service() call runs in the same loop)
    from controller.vehicle import ground_link_bench

    figures.update(ground_link_bench.run(quick))
    return figures


if __name__ == "__main__":
    for key, value in run().items():
        print(f"{key:32s} {value:10.2f}")

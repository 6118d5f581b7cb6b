"""What a user feels (``quadhil bench`` part ``run``), and the in-run references of every figure.

* ``run_wall_s``: ``quadhil run nominal-pulses --link memory`` from start to exit, a process of
  its own as a user starts it (interpreter start, imports, flight, telemetry, metrics, plots);
  ``run_flight_loop_s``: its flight loop (``metrics.json`` ``flight_wall_s``);
  ``run_wall_over_flight``: the first over the second (1.0: nothing but the flight costs
  time); ``run_other_s``: the difference (interpreter start, imports, outputs);
  ``run_logs_close_s``: closing the two tick logs into Parquet after the loop;
  ``run_tick_us``: flight-loop µs per tick. Medians of 3 runs (``quick``: 1).
* The references, measured in the same run (``references``): ``ref_pymavlink_us``, pymavlink's
  own ``pack`` + ``parse_buffer`` of one HIL_SENSOR, and ``ref_python_loop_us``, a pure-Python
  loop of float arithmetic (a quaternion integration, 1,000 steps). ``quadhil bench`` divides
  every ``*_us`` figure by both (``<key>_per_pymavlink``, ``<key>_per_pyloop``), so the numbers
  mean the same on any machine: compare those across machines, never the µs.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _best_us(fn, n: int, repeats: int = 5) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


def _python_loop() -> float:
    """1,000 steps of q <- q + ½ q ⊗ (0, ω) dt, normalised: plain floats, no library."""
    w, x, y, z = 1.0, 0.0, 0.0, 0.0
    p, q, r, dt = 0.3, -0.2, 0.1, 0.001
    for _ in range(1000):
        dw = -0.5 * (x * p + y * q + z * r) * dt
        dx = 0.5 * (w * p + y * r - z * q) * dt
        dy = 0.5 * (w * q + z * p - x * r) * dt
        dz = 0.5 * (w * r + x * q - y * p) * dt
        w, x, y, z = w + dw, x + dx, y + dy, z + dz
        n = (w * w + x * x + y * y + z * z) ** -0.5
        w, x, y, z = w * n, x * n, y * n, z * n
    return w


def references(quick: bool = False) -> dict[str, float]:
    """The in-run references: pymavlink pack + parse of a HIL_SENSOR [µs], the pure-Python
    reference loop [µs]."""
    from pymavlink.dialects.v20 import common as mavlink

    mav = mavlink.MAVLink(None, 1, 200)
    msg = mavlink.MAVLink_hil_sensor_message(
        1000, 0.012, -0.034, -9.806, 0.0012, -0.0021, 0.0003, 0.21, 0.01, 0.42,
        1013.25, 0.0, 12.5, 21.0, 0x1FFF, 0,
    )  # fmt: skip

    def pack_parse() -> None:
        mav.parse_buffer(msg.pack(mav))

    n = 500 if quick else 4000
    return {
        "ref_pymavlink_us": _best_us(pack_parse, n),
        "ref_python_loop_us": _best_us(_python_loop, max(10, n // 20)),
    }


def per_reference(figures: dict[str, float], refs: dict[str, float]) -> dict[str, float]:
    """Every ``*_us`` figure divided by each reference (the ratios that travel)."""
    out: dict[str, float] = {}
    for key, value in figures.items():
        if key.endswith("_us") and not key.startswith("ref_"):
            out[f"{key}_per_pymavlink"] = value / refs["ref_pymavlink_us"]
            out[f"{key}_per_pyloop"] = value / refs["ref_python_loop_us"]
    return out


def _one_run(python: str, mission: str, folder: Path) -> dict[str, float]:
    argv = [python, "-m", "missions.cli", "run", mission, "--link", "memory", "--quiet",
            "--out", str(folder)]  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"bench: quadhil run exited {proc.returncode}: {proc.stderr[-800:]}")
    metrics = json.loads((folder / "metrics.json").read_text())
    flight = metrics["flight_wall_s"]
    in_process = metrics["run_memory_wall_s"]  # the flight call, logs closed
    if not all((folder / name).is_file() for name in ("telemetry.csv", "flight.tlog")):
        raise RuntimeError(f"bench: {folder} lacks telemetry.csv or flight.tlog")
    plots = sorted(p.name for p in (folder / "plots").glob("*.png"))
    if len(plots) < 5:
        raise RuntimeError(f"bench: {folder}/plots has {plots}")
    return {
        "run_wall_s": wall,
        "run_flight_loop_s": flight,
        "run_logs_close_s": in_process - flight,
        "run_tick_us": flight / metrics["ticks"] * 1e6,
    }


def run(quick: bool = False, python: str = sys.executable) -> dict[str, float]:
    rounds = 1 if quick else 3
    runs = []
    with tempfile.TemporaryDirectory(prefix="quadhil-bench-run-") as tmp:
        for k in range(rounds):
            runs.append(_one_run(python, "nominal-pulses", Path(tmp) / f"r{k}"))
    med = {key: statistics.median(r[key] for r in runs) for key in runs[0]}
    figures = {
        "run_wall_s": med["run_wall_s"],
        "run_flight_loop_s": med["run_flight_loop_s"],
        "run_wall_over_flight": med["run_wall_s"] / med["run_flight_loop_s"],
        "run_other_s": med["run_wall_s"] - med["run_flight_loop_s"],
        "run_logs_close_s": med["run_logs_close_s"],
        "run_tick_us": med["run_tick_us"],
    }
    return figures


if __name__ == "__main__":
    for key, value in {**references(), **run(quick="--quick" in sys.argv)}.items():
        print(f"{key:<32} {value:10.3f}")

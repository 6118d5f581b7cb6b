"""Check flights of the real PX4 on our plant: take off, hover, land; what the truth did and
how far EKF2 was from it. Used by the tests (several seeds, two PX4 at once) and the bench.

    report = fly_check("/path/to/px4-sitl", "runs/px4/seed0", seed=0, hover_s=10.0)
    reports = fly_checks(build_root, out_root, seeds=range(10), hover_s={0: 10.0}, jobs=2)

Each report is a plain dict (it crosses process boundaries): the phase times [µs], the
truth in the hover (height above the take-off point, tilt), EKF2's errors per phase
(``missions.px4_ulog.ekf_errors``), wall and simulation time.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

TAKEOFF_M = 2.5


def fly_check(build_root: str, out_dir: str, seed: int, hover_s: float,
              takeoff_m: float = TAKEOFF_M, ground_s: float = 1.0) -> dict[str, Any]:
    """One flight: boot, arm, take off to ``takeoff_m``, hover ``hover_s``, land, disarm."""
    from hil_bridge.ticklog import read_ticklog
    from missions.px4_flight import Px4Flight, Px4Plan, px4_setup
    from missions.px4_sitl import Px4Build
    from missions.px4_ulog import ekf_errors

    flight = Px4Flight(px4_setup(seed=seed), Px4Build.at(build_root), out_dir)
    res = flight.fly(Px4Plan(takeoff_m=takeoff_m, ground_s=ground_s, hover_s=hover_s))
    window_s = min(5.0, hover_s)
    errs = ekf_errors(res.ulog, res.t_ready_us, res.t_arm_us, res.t_land_us, res.t_disarm_us,
                      hover_window_s=window_s)
    header, plant = read_ticklog(Path(out_dir) / "plant.csv")
    col = {c: i for i, c in enumerate(header)}
    t = plant[:, col["t_us"]]
    hover = (t >= res.t_hover_us) & (t < res.t_land_us)
    height = -(plant[hover, col["pos_d_m"]] - res.takeoff_ground_m)
    qx, qy = plant[hover, col["true_qx"]], plant[hover, col["true_qy"]]
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (qx * qx + qy * qy), -1.0, 1.0)))
    return {
        "seed": seed,
        "instance": res.instance,
        "phases_us": {k: getattr(res, k) for k in (
            "t_ready_us", "t_arm_us", "t_hover_us", "t_land_us", "t_disarm_us", "t_end_us")},
        "hover_s": (res.t_land_us - res.t_hover_us) * 1e-6,
        "hover_height_m": (float(height.min()), float(height.max())),
        "hover_tilt_max_deg": float(tilt.max()),
        "ekf": dataclasses.asdict(errs),
        "wall_s": res.wall_s,
        "sim_s": res.sim_s,
        "real_time_factor": res.real_time_factor,
        "hover_real_time_factor": (res.t_land_us - res.t_hover_us) * 1e-6 / res.hover_wall_s,
        "missing_replies": res.counters.missing_replies,
        "stale_replies": res.counters.stale_replies,
    }


def fly_checks(build_root: str, out_root: str, seeds: Any, hover_s: dict[int, float] | None
               = None, default_hover_s: float = 5.0, jobs: int = 2) -> dict[int, dict]:
    """``fly_check`` for each seed, ``jobs`` PX4 instances at once (own processes); a
    flight that failed gives ``{"seed": N, "error": message}``."""
    hover_s = hover_s or {}
    ctx = get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, jobs), mp_context=ctx) as pool:
        futures = {
            seed: pool.submit(fly_check, build_root, str(Path(out_root) / f"seed{seed}"), seed,
                              hover_s.get(seed, default_hover_s))
            for seed in seeds
        }
        out: dict[int, dict] = {}
        for seed, fut in futures.items():
            try:
                out[seed] = fut.result()
            except Exception as exc:  # the seed's report names the failure
                out[seed] = {"seed": seed, "error": f"{type(exc).__name__}: {exc}"}
        return out

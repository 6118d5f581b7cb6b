"""``quadhil run MISSION --autopilot px4``: a mission flown by the real PX4 on our plant.

The plant gets PX4's settings (``px4_flight.px4_setup``: TCP, 250 Hz, px4 lockstep policy,
quad-X, ground start); PX4 takes off through MAVSDK to the mission's ``start_height_m``
and hovers ``HOVER_S``; then the mission runs, its mission time 0 being PX4's first tick in
offboard: the mission's attitude events go through the same sequencer and trajectory
generator (20) as on our vehicle, and each tick's command q_c is PX4's offboard attitude
set point (its own attitude and rate controllers track it); the plant's events (payload,
disturbance, motor) run on the same mission time. Adaptation switches mean nothing to
PX4 and are ignored. After ``duration_s`` PX4 lands by itself (MAVSDK land).

Outputs as for our own vehicle: ``plant.csv`` (truth), ``vehicle.csv`` (PX4's side, one
row per plant tick of the mission: its estimate from the ULog's ``vehicle_attitude`` and
``vehicle_angular_velocity``, its height estimate from ``vehicle_local_position``, the
command and reference we sent; NaN for what PX4 has no counterpart of), so telemetry.csv,
metrics.json and the plots come from the runner's own code; ``flight.tlog`` (the HIL link),
PX4's ULog copied to ``px4.ulg`` (its folder stays in ``px4/``), ``px4_flight.json`` (the
phase times, the EKF2 errors against the truth).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from missions.mission_file import Mission

HOVER_S = 3.0  # hover after the take-off before the mission starts [s]


class _Command:
    """The mission's command per tick: sequencer -> reference q_r -> generator q_c."""

    def __init__(self, mission: Mission, yaw_rad: float, dt_s: float):
        from controller.core.parameters import PARAM_SPECS
        from controller.law import quat
        from controller.law.sequencer import Sequencer
        from controller.law.trajectory import TrajectoryGenerator

        defaults = {s.name: s.default for s in PARAM_SPECS}
        p = {**defaults, **dict(mission.controller)}
        self.quat = quat
        self.seq = Sequencer()
        self.seq.load(mission.controller_events)
        self.seq.hold(0.0, 0.0, yaw_rad, None)
        self.gen = TrajectoryGenerator(p["ATT_W0"], p["ATT_D"], dt_s)
        self.gen.reset(quat.from_euler_zyx(0.0, 0.0, yaw_rad))
        self.rows: list[tuple[float, ...]] = []

    def __call__(self, mission_t_us: int) -> tuple[float, float, float, float]:
        seq = self.seq
        seq.step(mission_t_us)
        q_r = self.quat.from_euler_zyx(seq.roll_ref_rad, seq.pitch_rad, seq.yaw_rad)
        cmd = self.gen.step(q_r)
        self.rows.append((mission_t_us, *cmd.q_c, *cmd.omega_c_rad_s, *q_r))
        return cmd.q_c


def fly_px4(mission: Mission, out: Path, options: Any) -> dict[str, Any]:
    """Fly ``mission`` with the real PX4 (build ``options.px4_build``); writes plant.csv,
    vehicle.csv, flight.tlog, px4.ulg, px4_flight.json; returns the run's extra metrics."""
    from missions.px4_flight import Px4Flight, Px4Plan, px4_setup
    from missions.px4_sitl import Px4Build, Px4Error
    from missions.px4_ulog import ekf_errors
    from missions.runner import RunError

    if not options.px4_build:
        raise RunError("--autopilot px4 needs --px4-build DIR (or PX4_SITL_BUILD)")
    try:
        build = Px4Build.at(options.px4_build)
    except Px4Error as exc:
        raise RunError(str(exc)) from None
    base = mission.plant_setup()
    setup = px4_setup(base, events=())
    flight = Px4Flight(setup, build, out, progress=options.progress)
    command = _Command(mission, setup.start_yaw_rad, setup.dt_us * 1e-6)
    plan = Px4Plan(takeoff_m=mission.start_height_m, hover_s=HOVER_S, program=command,
                   program_s=mission.duration_s, plant_events=base.events)
    try:
        res = flight.fly(plan)
    except Px4Error as exc:
        raise RunError(f"{mission.name}: PX4 flight: {exc}") from None
    shutil.copyfile(res.ulog, out / "px4.ulg")
    rows = write_vehicle_log(out / "vehicle.csv", out / "plant.csv", out / "px4.ulg",
                             command.rows, res, mission)
    errs = ekf_errors(out / "px4.ulg", res.t_ready_us, res.t_arm_us, res.t_land_us,
                      res.t_disarm_us, hover_window_s=HOVER_S)
    doc = {"phases_us": {k: getattr(res, k) for k in (
        "t_ready_us", "t_arm_us", "t_hover_us", "t_offboard_us", "t_land_us", "t_disarm_us",
        "t_end_us")}, "px4_instance": res.instance, "ekf2_vs_truth": dataclasses.asdict(errs)}
    (out / "px4_flight.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return {
        "link": "tcp (PX4 SITL)",
        "mode": "lockstep",
        "autopilot": "px4",
        "flight_wall_s": res.wall_s,
        "real_time_factor": res.real_time_factor,
        "plant_ticks": rows,
        "link_counters": {"plant": res.counters.as_dict()},
        "ekf2_vs_truth": dataclasses.asdict(errs),
    }


def write_vehicle_log(path: Path, plant_csv: Path, ulog: Path, command_rows: list,
                      res: Any, mission: Mission) -> int:
    """PX4's side of the mission as a vehicle log (``vehicle_stream.VEHICLE_COLUMNS``) at
    the plant's ticks from mission time 0 to ``duration_s``; returns its rows."""
    from hil_bridge.ticklog import read_ticklog, write_csv
    from missions.px4_ulog import load
    from missions.vehicle_stream import VEHICLE_COLUMNS

    header, plant = read_ticklog(plant_csv)
    t_us = plant[:, header.index("t_us")].astype(np.int64)
    t0 = res.t_offboard_us
    cmd = np.array(command_rows, dtype=float)
    cmd_t = cmd[:, 0].astype(np.int64) + t0
    keep = (t_us >= t0) & (t_us <= t0 + round(mission.duration_s * 1e6))
    t_us = t_us[keep]
    d = load(ulog, ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_local_position"))

    def held(topic: str, fields: list[str]) -> np.ndarray:
        tt = d[topic]["timestamp"].astype(np.int64)
        v = np.stack([d[topic][f] for f in fields], 1).astype(float)
        idx = np.searchsorted(tt, t_us, side="right") - 1
        out = np.full((len(t_us), len(fields)), math.nan)
        ok = idx >= 0
        out[ok] = v[idx[ok]]
        return out

    est_q = held("vehicle_attitude", [f"q[{i}]" for i in range(4)])
    est_w = held("vehicle_angular_velocity", [f"xyz[{i}]" for i in range(3)])
    lz = held("vehicle_local_position", ["z"])[:, 0]
    ci = np.searchsorted(cmd_t, t_us)
    ci = np.clip(ci, 0, len(cmd_t) - 1)
    c = cmd[ci]
    n = len(t_us)
    cols: dict[str, np.ndarray] = {
        "t_us": t_us.astype(float), "mission_t_us": (t_us - t0).astype(float),
        "armed": np.ones(n), "adaptive": np.zeros(n),
        "height_sp_m": np.full(n, mission.start_height_m),
        "height_est_m": -lz - res.takeoff_ground_m,
    }
    for i, a in enumerate("wxyz"):
        cols[f"est_q{a}"] = est_q[:, i]
        cols[f"cmd_q{a}"] = c[:, 1 + i]
        cols[f"ref_q{a}"] = c[:, 8 + i]
    for i, a in enumerate("pqr"):
        cols[f"est_{a}_rad_s"] = est_w[:, i]
        cols[f"cmd_{a}_rad_s"] = c[:, 5 + i]
    nan = np.full(n, math.nan)
    write_csv(path, VEHICLE_COLUMNS, np.stack([cols.get(k, nan) for k in VEHICLE_COLUMNS], -1))
    return n
